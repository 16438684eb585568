"""The one markdown-table builder: every table the package writes as text (``compare``,
``aggregate``, the readings study, the figures' companion ``.md`` files) goes through it."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence


def table(headers: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """A GitHub markdown table, one line per row, ending in a newline. Cells are
    written with ``str``; a ``|`` inside a cell is escaped so it cannot split it."""

    def line(cells: Sequence[object]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    body = [line(r) for r in rows]
    return "\n".join([line(headers), "|" + " --- |" * len(headers), *body]) + "\n"


def splice(text: str, tag: str, body: str) -> str:
    """``text`` with what lies between its lines ``<!-- TAG: begin -->`` and
    ``<!-- TAG: end -->`` replaced by ``body`` (the documentation's generated blocks)."""
    begin, end = f"<!-- {tag}: begin -->", f"<!-- {tag}: end -->"
    if begin not in text or end not in text:
        raise ValueError(f"no '{begin}' ... '{end}' lines")
    pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    return pattern.sub(lambda _: f"{begin}\n{body.strip()}\n{end}", text)


def clock(seconds: float) -> str:
    """A wall time for a table: "2 h 05 min", "37 min 56 s"."""
    h, rest = divmod(round(seconds), 3600)
    return f"{h} h {rest // 60:02d} min" if h else f"{rest // 60} min {rest % 60:02d} s"
