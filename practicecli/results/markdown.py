"""The one markdown-table builder: every table the package writes as text (``compare``,
``aggregate``, the readings study, the figures' companion ``.md`` files) goes through it."""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def table(headers: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """A GitHub markdown table, one line per row, ending in a newline. Cells are
    written with ``str``; a ``|`` inside a cell is escaped so it cannot split it."""

    def line(cells: Sequence[object]) -> str:
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    body = [line(r) for r in rows]
    return "\n".join([line(headers), "|" + " --- |" * len(headers), *body]) + "\n"
