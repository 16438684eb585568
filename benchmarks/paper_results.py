"""Redraw issue 17's results from the banked paper runs into the documentation.

    python benchmarks/paper_results.py [STORE]     # STORE: default evidence/paper

Runs the documented commands on STORE and writes what they print into docs/:

- ``practice plot fig5.5 fig5.10 fig6.1 table5.1`` into ``docs/evidence/paper/`` (a figure
  whose runs are not all banked yet is reported and skipped);
- ``practice compare base one-step iterative`` per maze (maze8 at paper, maze16 at the
  profile its panel has), and a table of every run (status, wall time, the CPUs its
  sessions ran on, episodes to the threshold, final return), between the marker lines
  ``<!-- paper compare: begin/end -->`` and ``<!-- paper runs: begin/end -->`` of
  docs/results.md;
- ``practice report`` into ``docs/evidence/paper/report.md``.

Every number comes from the store; nothing is typed in by hand, except the CPUs of the
runs made before manifests recorded their sessions (2026-12-17), which come from the
session notes and are marked as such.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from practicecli import analysis, markdown, oracle, report, store
from practicecli.profiles import resolve

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "results.md"
README = ROOT / "README.md"
OUT = ROOT / "docs" / "evidence" / "paper"
FIGURES = ("fig5.5", "fig5.10", "fig6.1", "table5.1")
COMPARED = {"maze8": "paper", "maze16": "quick"}  # the profile each panel is run at

# CPUs of runs made (or begun) before manifests recorded sessions, from the session notes.
NOTED_CPUS = {
    ("maze8", "base", 0): "Intel Xeon (AVX2, AVX-512, AMX)",
    ("maze8", "base", 1): "Intel Xeon (AVX2, AVX-512, AMX)",
    ("maze8", "base", 2): "Intel Xeon (AVX2, AVX-512, AMX)",
    ("maze8", "base", 3): "AMD EPYC (AVX2)",
    ("maze8", "base", 4): "AMD EPYC (AVX2)",
    ("maze8", "one-step", 0): "AMD EPYC (AVX2)",
    ("maze16", "base", 0): "AMD EPYC (AVX2)",
    ("maze16", "base", 1): "AMD EPYC (AVX2)",
    ("maze8", "one-step", 1): "AMD EPYC (AVX2)",
    ("maze8", "iterative", 0): "AMD EPYC (AVX2)",
}


def practice(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "practicecli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)


def duration(seconds: float) -> str:
    h, rest = divmod(round(seconds), 3600)
    return f"{h} h {rest // 60:02d} min" if h else f"{rest // 60} min {rest % 60:02d} s"


def runs_table(results: store.Store) -> str:
    rows = []
    for m in sorted(results.manifests(), key=lambda m: (m.env, m.reading, m.method, m.seed)):
        noted = NOTED_CPUS.get((m.env, m.method, m.seed), "not recorded")
        before = float(m.sessions[0]["wall_s_before"]) if m.sessions else m.wall_s
        cpus = " and ".join(m.cpus())
        if before > 0 and cpus == noted:  # begun before manifests recorded sessions
            cpus = f"{cpus} (the first {duration(before)} from the session notes)"
        elif before > 0:
            earlier = f"{noted} (session notes)" if noted != "not recorded" else noted
            cpus = f"{earlier} for the first {duration(before)}, then {cpus}" if cpus else earlier
        time_, final = "", ""
        runs = analysis.load_method_runs(results, m.run_spec(), [m.seed])
        if runs is not None and m.status == "done":
            scores = analysis.per_seed_scores(runs, 0.0)
            t = float(scores["time"][0])
            time_ = f"{t:.0f}" if t < analysis.stats.CENSORED / 2 else "never"
            final = f"{float(scores['final'][0]):.1f}"
        commits = [str(c)[:7] for c in dict.fromkeys(s.get("commit") for s in m.sessions) if c]
        commit = ", ".join(commits) or (m.git_commit or "?")[:7]
        if before > 0 and m.sessions:  # the code of the sessions before is not recorded
            commit = f"not recorded, then {commit}"
        rows.append(
            [m.env, m.method, f"`{m.reading}`", m.profile, m.seed, m.status,
             duration(m.wall_s), cpus, commit, time_, final]
        )  # fmt: skip
    headers = ["env", "method", "reading", "profile", "seed", "status", "wall time", "CPU",
               "code", "episodes to 0", "final return"]  # fmt: skip
    return markdown.table(headers, rows)


# What issue 17 banks: (env, method, profile) -> seeds 0-4 each (fig5.5, fig5.10).
WANTED = [("maze8", m, "paper") for m in ("base", "one-step", "iterative")] + [
    ("maze16", m, "quick") for m in ("base", "one-step", "iterative")
]
JUDGED = (1, 4, 7)  # the maze claims these runs judge


def readme_block(where: Path, results: store.Store, tables: list[str]) -> str:
    """The README's results at the thesis's budgets: the verdicts of the maze claims,
    the figures with their commands and oracle line, the compare tables."""
    done = [m for m in results.manifests() if m.status == "done" and m.reading == "eps-per-step"]
    count = {k: sum((m.env, m.method, m.profile) == k for m in done) for k in WANTED}
    n = sum(min(5, c) for c in count.values())
    short = ", ".join(f"{e}/{m} ({count[(e, m, p)]} of 5 seeds)" for e, m, p in WANTED
                      if count[(e, m, p)] < 5)  # fmt: skip
    want = 5 * len(WANTED)
    state = f"complete, all {n}" if n >= want else f"in progress, {n} of {want}"
    rows = []
    for c in report.assess(results):
        if c.claim.number in JUDGED:
            rows.append(
                [c.claim.number, c.claim.figure.replace("+", ", "), c.claim.words, c.verdict]
            )
    floor = {
        env: oracle.oracle_for(resolve(env, "base", prof)).first_threshold_episode
        for env, prof in COMPARED.items()
    }
    figs = [
        ("fig5.5", "maze8 base vs one-step at paper"),
        ("fig5.10", "8x8 at paper, 16x16 at quick"),
        ("fig6.1", "conv-3 activations, one-step seeds pooled"),
    ]
    drawn = [(f, words) for f, words in figs if (OUT / f"{f}.png").exists()]
    parts = [
        f"**At the thesis's budgets** (issue 17; {state} runs banked in `{where}`, "
        "default reading; the 16x16 panel at the quick profile, its paper cost being over "
        "the 8-hour rule). `practice report --results-dir evidence/paper` judges:",
        "",
        markdown.table(["claim", "figure", "the thesis says", "verdict"], rows),
        "",
    ]
    for f, words in drawn:
        parts += [f"`practice plot {f} --results-dir {where}` ({words}):", "",
                  f"![{f} from {where}](docs/evidence/paper/{f}.png)", ""]  # fmt: skip
    parts += [
        f"The dashed line is the optimal policy under the same ε and move cap "
        f"(`practice oracle fig5.10`): its 10-episode mean reaches 0 after {floor['maze8']} "
        f"episodes on 8x8 (paper) and {floor['maze16']} on 16x16 (quick). Table 5.1: "
        "[docs/evidence/paper/table5.1.md](docs/evidence/paper/table5.1.md)."
        + (f" Short of 5 seeds so far: {short}." if short else ""),
        "",
        *[t.split("\n\n*")[0] + "\n" for t in tables if not t.startswith("\n")],
    ]
    return "\n".join(parts)


def splice(text: str, name: str, body: str) -> str:
    begin, end = f"<!-- paper {name}: begin -->", f"<!-- paper {name}: end -->"
    if begin not in text:
        raise SystemExit(f"no '{begin}' line")
    pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    return pattern.sub(lambda _: f"{begin}\n{body.strip()}\n{end}", text)


def main() -> None:
    where = Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else ROOT / "evidence" / "paper"
    if where.is_relative_to(ROOT):  # the page names the store as a reader's checkout has it
        where = where.relative_to(ROOT)
    OUT.mkdir(parents=True, exist_ok=True)
    for fig in FIGURES:
        r = practice("plot", fig, "--results-dir", str(where), "--figures-dir", str(OUT))
        print(r.stdout.strip() or r.stderr.strip())
    tables = []
    for env, profile in COMPARED.items():
        missing = ""
        for methods in (["base", "one-step", "iterative"], ["base", "one-step"], ["base"]):
            r = practice("compare", *methods, "--env", env, "--profile", profile,
                         "--results-dir", str(where), "--format", "markdown")  # fmt: skip
            if r.returncode == 0:
                break
            missing = missing or r.stderr.strip().removeprefix("error: ")
        table = r.stdout.strip() if r.returncode == 0 else ""
        tables.append(table + (f"\n\n*{env}: {missing}*" if missing else ""))
    results = store.Store(ROOT / where)
    README.write_text(splice(README.read_text(), "gallery", readme_block(where, results, tables)))
    text = PAGE.read_text()
    text = splice(text, "compare", "\n\n".join(tables))
    text = splice(text, "runs", runs_table(results))
    PAGE.write_text(text)
    r = practice("report", "--results-dir", str(where), "--output", str(OUT / "report.md"))
    print(r.stdout.strip() or r.stderr.strip())
    print(f"wrote {PAGE.relative_to(ROOT)} and {OUT.relative_to(ROOT)}/")


if __name__ == "__main__":
    main()
