"""`practice report --html FILE`: the report as one self-contained web page.

Everything the markdown report says (``report.assess``), with each claim's figure drawn
from the same store and embedded as a base64 PNG, the readings, the run inventory, and
the machines and versions the runs were made with. The page needs no network to view:
no scripts, fonts or style sheets are fetched. It is plain semantic HTML (headings,
tables with header cells and captions, figures with alt text) with a print style sheet.
"""

from __future__ import annotations

import base64
import html
import re
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from practicecli.errors import PracticeError
from practicecli.look import figures, origin
from practicecli.results import provenance, store
from practicecli.run.progress import fmt_duration
from practicecli.specs import readings
from practicecli.specs.readings import Reading
from practicecli.thesis import experiments, report

STYLE = """
:root { --ink: #1b1f24; --muted: #57606a; --line: #d0d7de; --bg: #ffffff; }
* { box-sizing: border-box; }
body { margin: 0; background: var(--bg); color: var(--ink);
  font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; }
main { max-width: 1100px; margin: 0 auto; padding: 1.2rem 1.5rem 3rem; }
h1 { font-size: 1.7rem; margin: 0 0 .3rem; }
h2 { font-size: 1.3rem; margin: 2rem 0 .5rem; border-bottom: 1px solid var(--line); }
h3 { font-size: 1.05rem; margin: 1.2rem 0 .4rem; }
p.lead { color: var(--muted); margin: 0 0 .8rem; }
table { border-collapse: collapse; width: 100%; margin: .4rem 0 1rem; font-size: .92rem; }
caption { text-align: left; font-weight: 600; padding: .2rem 0; }
th, td { border: 1px solid var(--line); padding: .3rem .5rem; text-align: left;
  vertical-align: top; }
thead th { background: #f6f8fa; }
blockquote { margin: .5rem 0; padding: .3rem .9rem; border-left: 4px solid var(--line);
  color: var(--muted); font-style: italic; }
code { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: .88em;
  background: #f6f8fa; padding: 0 .2em; border-radius: 3px; }
.badge { display: inline-block; font-weight: 700; padding: .05rem .45rem;
  border-radius: 4px; border: 1px solid; white-space: nowrap; }
.supported { color: #0a5b24; background: #dafbe1; border-color: #4ac26b; }
.not-supported { color: #82071e; background: #ffebe9; border-color: #ff8182; }
.inconclusive { color: #633c01; background: #fff8c5; border-color: #d4a72c; }
.infeasible { color: #3e1f79; background: #fbefff; border-color: #c297ff; }
p.verdict { font-size: 1.02rem; }
figure { margin: .8rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--line); }
figcaption { color: var(--muted); font-size: .9rem; }
.missing { color: var(--muted); }
footer { color: var(--muted); font-size: .85rem; margin-top: 2rem; }
@media print {
  body { font-size: 10.5pt; }
  main { max-width: none; padding: 0; }
  section.claim, figure, table { break-inside: avoid; }
  h2 { break-after: avoid; }
  .badge { border-width: 2px; }
}
"""

CATEGORY_CLASS = {
    "supported": "supported",
    "not supported": "not-supported",
    "inconclusive": "inconclusive",
    "infeasible": "infeasible",
}


def inline(text: str) -> str:
    """The report's markdown spans as HTML: `code` and **bold**, everything escaped."""
    out = html.escape(text, quote=False)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)


def _bullet(line: str) -> str:
    return inline(line.removeprefix("- "))


def badge(category: str) -> str:
    return f'<span class="badge {CATEGORY_CLASS[category]}">{html.escape(category)}</span>'


def _by_reading_cell(cell: str) -> str:
    return badge(cell) if cell in CATEGORY_CLASS else html.escape(cell)


def _table(
    caption: str, header: Sequence[str], rows: Sequence[Sequence[str]], id_: str = ""
) -> str:
    """A table with a caption and header cells; cells are HTML already."""
    head = "".join(f'<th scope="col">{html.escape(h)}</th>' for h in header)
    body = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows)
    ident = f' id="{id_}"' if id_ else ""
    return (
        f"<table{ident}><caption>{html.escape(caption)}</caption>"
        f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    )


def alt_text(fig: experiments.Figure, drawn: origin.Drawn) -> str:
    """What the figure shows, for a reader who cannot see it."""
    seeds = ", ".join(f"{k} ({n} seeds)" for k, n in drawn.seeds.items())
    shows = {
        "reward": "mean training return per episode over seeds, with a shaded band, for "
        + (seeds or "the methods")
        + "; the thesis's threshold is a dotted line and, on the maze, the optimal policy's "
        "expected return under the same ε is dashed",
        "epsilon": "ε per episode for " + (seeds or "the methods"),
        "activations": "conv-3 activation maps of the practice network after practice and "
        "of the Q network after RL training, the framed filters with their correlation",
        "table": "the hyperparameters of the runs, as a table",
    }.get(fig.kind, fig.title)
    prof = f", profile {drawn.profile}" if drawn.profile else ""
    return f"{fig.id}: {fig.title}{prof}. Shows {shows}."


def draw_embedded(
    fig_id: str, results: store.Store, profile: str | None, reading: Reading, work: Path
) -> str:
    """One figure as an HTML <figure> with its PNG inline, or a note saying why not."""
    fig = experiments.get_figure(fig_id)
    try:
        drawn = figures.draw(fig, results, work, profile, reading=reading)
    except PracticeError as exc:
        return f'<p class="missing">{html.escape(fig_id)} is not drawn: {inline(str(exc))}</p>'
    png = next(p for p in drawn.files if p.suffix == ".png")
    data = base64.b64encode(png.read_bytes()).decode("ascii")
    alt = html.escape(alt_text(fig, drawn))
    caption = inline(f"{fig.id}: {fig.title} ({fig.source})")
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{alt}">'
        f"<figcaption>{caption}</figcaption></figure>"
    )


def inventory_rows(manifests: Sequence[store.Manifest]) -> list[list[str]]:
    """One row per (env, method, reading, profile): seeds, status, wall time, commits."""
    groups: dict[tuple[str, str, str, str], list[store.Manifest]] = {}
    for m in manifests:
        groups.setdefault((m.env, m.method, m.reading, m.profile), []).append(m)
    rows = []
    for (env, method, reading, profile), ms in sorted(groups.items()):
        seeds = sorted(m.seed for m in ms)
        status: dict[str, int] = {}
        for m in ms:
            status[m.status] = status.get(m.status, 0) + 1
        walls = sorted(float(m.wall_s or 0.0) for m in ms)
        wall = f"{fmt_duration(walls[len(walls) // 2])} median, {fmt_duration(sum(walls))} in all"
        commits = sorted({(m.git_commit or "unknown")[:7] for m in ms})
        cpus = list(dict.fromkeys(c for m in ms for c in m.cpus())) or ["not recorded"]
        rows.append(
            [
                html.escape(env),
                html.escape(method),
                f"<code>{html.escape(reading)}</code>",
                html.escape(profile),
                html.escape(", ".join(map(str, seeds))),
                html.escape(", ".join(f"{n} {s}" for s, n in sorted(status.items()))),
                html.escape(wall),
                html.escape("; ".join(cpus)),
                html.escape(", ".join(commits)),
            ]
        )
    return rows


def version_rows(manifests: Sequence[store.Manifest]) -> list[list[str]]:
    """Each distinct set of versions (and platform) the runs were made with, and how many."""
    counts: dict[tuple[tuple[str, str], ...], int] = {}
    for m in manifests:
        key = (*sorted((k, str(x)) for k, x in m.versions.items()), ("device", m.device),
               ("torch threads", str(m.threads)))  # fmt: skip
        counts[key] = counts.get(key, 0) + 1
    return [
        [str(n), "<br>".join(f"{html.escape(k)} {html.escape(x)}" for k, x in key)]
        for key, n in sorted(counts.items(), key=lambda kv: -kv[1])
    ]


def reading_rows(used: Sequence[str], chosen: Reading) -> list[list[str]]:
    rows = []
    for name in dict.fromkeys([chosen.name, *used]):
        r = chosen if name == chosen.name else readings.READINGS.get(name)
        overrides = r.describe_overrides() if r else "(a --set combination: see the manifests)"
        role = "judged here" if name == chosen.name else "in the store, not used"
        rows.append([f"<code>{html.escape(name)}</code>", inline(overrides), role])
    return rows


def render(
    results: store.Store,
    profile: str | None = None,
    reading: Reading | None = None,
    machine: dict[str, Any] | None = None,
) -> str:
    """The whole page, as a string."""
    r = readings.get(reading)
    claims = report.assess(results, profile, r)
    manifests = results.manifests()
    summary = _table(
        "Verdicts, one per claim of the thesis",
        ["claim", "figure", "the thesis says", "verdict", "why"],
        [
            [
                f'<a href="#claim-{c.claim.number}">{c.claim.number}</a>',
                html.escape(c.claim.figure.replace("+", ", ")),
                inline(_short(c.claim.words, 90)),
                badge(c.category),
                inline(_short(_reason(c), 130)),
            ]
            for c in claims
        ],
        id_="verdicts",
    )
    parts = [
        "<!doctype html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        "<title>Does the thesis hold up? practicecli report</title>",
        f"<style>{STYLE}</style></head><body><main>",
        "<header><h1>Does the thesis hold up?</h1>",
        "<p class=\"lead\">Kancharla (2019), &ldquo;'Practice' for Enhancing the Performance "
        "of a Deep Reinforcement Learning Agent&rdquo;, checked by practicecli "
        f"{html.escape(provenance.versions().get('practicecli', ''))} on "
        f"{html.escape(str(len(manifests)))} runs in <code>{html.escape(str(results.root))}"
        "</code>.</p></header>",
        summary,
    ]
    headers, rows = report.verdicts_by_reading(results, profile, claims, r)
    if len(headers) > 2:
        parts.append(
            _table(
                "Every verdict under every reading. " + report.BY_READING_WORDS.replace("`", ""),
                [h.replace("`", "") for h in headers],
                [[html.escape(row[0]), *(_by_reading_cell(c) for c in row[1:])] for row in rows],
                id_="by-reading",
            )
        )
    parts += [f"<p>{inline(p)}</p>" for p in report.intro(r)]
    with tempfile.TemporaryDirectory(prefix="practice-report-") as tmp:
        work = Path(tmp)
        for c in claims:
            parts.append(_claim_section(c, results, profile, r, work))
    parts += [
        '<section id="readings"><h2>Readings</h2>',
        "<p>How the thesis's open maze settings are read (<code>practice readings</code>); "
        "runs of different readings are never averaged together.</p>",
        _table(
            "Readings",
            ["reading", "overrides", "role"],
            reading_rows([m.reading for m in manifests], r),
        ),
        "</section>",
        '<section id="runs"><h2>Run inventory</h2>',
        _table(
            "Runs in the store",
            [
                "env",
                "method",
                "reading",
                "profile",
                "seeds",
                "status",
                "wall time",
                "CPU",
                "commit",
            ],
            inventory_rows(manifests),
        ),
        "</section>",
        '<section id="machines"><h2>Machines and versions</h2>',
        _table("Versions the runs were made with", ["runs", "versions"], version_rows(manifests)),
    ]
    if machine:
        parts.append(
            _table(
                "The machine this page was made on",
                ["field", "value"],
                [[html.escape(k), html.escape(str(v))] for k, v in machine.items()],
            )
        )
    made = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    parts += [
        "</section>",
        f"<footer><p>Made {made} by <code>practice report --html</code>. Every number comes "
        "from the store's episode rows; the rules were declared before the runs "
        "(<code>practicecli/thesis/report.py</code>).</p></footer>",
        "</main></body></html>",
    ]
    return "\n".join(parts) + "\n"


def _reason(c: report.ClaimResult) -> str:
    """The verdict's words after its category: the caveats, or what the numbers lean to;
    where the verdict is the bare category, the judged comparisons it came from (their
    numbers and intervals), not the run context."""
    rest = c.verdict.reason()
    if rest:
        return rest
    judged = [
        d.removeprefix("- ").replace("**", "")
        for d in c.outcome.details
        if d.rstrip().endswith("**")  # a comparison's line ends in its own verdict, in bold
    ]
    return "; ".join(judged) or (c.outcome.context or "")


def _short(words: str, limit: int = 140) -> str:
    """At most ``limit`` characters, cut at a word. A command at the end (a code span)
    is kept whole, the words before it cut instead; a cut never leaves a code span
    open."""
    if len(words) <= limit:
        return words
    end = re.search(r"`[^`]+`\s*$", words)
    if end and len(end.group(0)) <= limit // 2:
        room = limit - len(end.group(0)) - 2
        return words[: end.start()][:room].rsplit(" ", 1)[0] + " … " + end.group(0)
    cut = words[: limit - 1].rsplit(" ", 1)[0]
    if cut.count("`") % 2:
        cut = cut[: cut.rindex("`")].rstrip()
    return cut + " …"


def _claim_section(
    c: report.ClaimResult, results: store.Store, profile: str | None, r: Reading, work: Path
) -> str:
    n = c.claim.number
    items = "".join(f"<li>{_bullet(line)}</li>" for line in c.outcome.details)
    context = f" ({inline(c.outcome.context)})" if c.outcome.context else ""
    figs = "".join(
        draw_embedded(fid, results, profile, r, work) for fid in c.claim.figure.split("+")
    )
    metrics = f"<p><strong>Metric.</strong> {inline(c.metrics)}</p>" if c.metrics else ""
    return (
        f'<section class="claim" id="claim-{n}" aria-labelledby="claim-{n}-h">'
        f'<h2 id="claim-{n}-h">Claim {n} ({html.escape(c.claim.figure.replace("+", ", "))})</h2>'
        f"<blockquote><p>{inline(c.claim.words)}</p></blockquote>"
        f"{metrics}<p><strong>Rule.</strong> {inline(c.rule)}</p>"
        f"<h3>Our numbers</h3><ul>{items or '<li>none</li>'}</ul>"
        f'<p class="verdict">{badge(c.category)} <strong>Verdict:</strong> '
        f"{inline(str(c.verdict))}{context}</p>{figs}</section>"
    )
