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
- ``practice report`` into ``docs/evidence/paper/report.md``;
- fig5.5 under ``literal`` beside the default reading (issue 17: how much claim 1 owes
  the reading): claim 1's line and verdict under each, ``practice compare base one-step
  --reading eps-per-step --reading literal`` and ``practice plot fig5.5 --reading
  literal``, between ``<!-- paper literal: begin/end -->`` of docs/results.md, with a
  sentence in the README's block.

Every number comes from the store; nothing is typed in by hand, except the CPUs of the
runs made before manifests recorded their sessions (2026-12-17), which come from the
session notes and are marked as such.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from practicecli.results import markdown, store
from practicecli.specs import readings
from practicecli.specs.profiles import resolve
from practicecli.specs.readings import DEFAULT_READING
from practicecli.thesis import analysis, oracle, report

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "results.md"
README = ROOT / "README.md"
OUT = ROOT / "docs" / "evidence" / "paper"
FIGURES = ("fig5.5", "fig5.10", "fig6.1", "table5.1")
# the profile each panel is compared at (maze16: paper once issue 38's runs are all banked)
COMPARED = {"maze8": "paper", "maze16": "quick"}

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


def runs_table(results: store.Store) -> str:
    rows = []
    for m in sorted(results.manifests(), key=lambda m: (m.env, m.reading, m.method, m.seed)):
        noted = NOTED_CPUS.get((m.env, m.method, m.seed), "not recorded")
        before = float(m.sessions[0]["wall_s_before"]) if m.sessions else m.wall_s
        cpus = " and ".join(m.cpus())
        if before > 0 and cpus == noted:  # begun before manifests recorded sessions
            cpus = f"{cpus} (the first {markdown.clock(before)} from the session notes)"
        elif before > 0:
            earlier = f"{noted} (session notes)" if noted != "not recorded" else noted
            cpus = (
                f"{earlier} for the first {markdown.clock(before)}, then {cpus}"
                if cpus
                else earlier
            )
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
             markdown.clock(m.wall_s), cpus, commit, time_, final]
        )  # fmt: skip
    headers = ["env", "method", "reading", "profile", "seed", "status", "wall time", "CPU",
               "code", "episodes to 0", "final return"]  # fmt: skip
    return markdown.table(headers, rows)


# What issue 17 banks: (env, method, profile) -> seeds 0-4 each (fig5.5, fig5.10).
WANTED = [("maze8", m, "paper") for m in ("base", "one-step", "iterative")] + [
    ("maze16", m, "quick") for m in ("base", "one-step", "iterative")
]
# What issue 38 banks: fig5.10's 16x16 panel at the thesis's budget, seeds 0-4 each.
MAZE16_PAPER = [("maze16", m, "paper") for m in ("iterative", "one-step", "base")]
JUDGED = (1, 4, 7)  # the maze claims these runs judge
LITERAL = "literal"  # fig5.5 is run under it too, beside the default reading
BO = ("base", "one-step")


def literal_state(results: store.Store) -> tuple[int, str]:
    """(runs banked, "N of 10 runs banked (base 3 of 5, one-step 1 of 5)")."""
    done = [m for m in results.manifests()
            if m.status == "done" and m.reading == LITERAL and m.profile == "paper"
            and m.env == "maze8"]  # fmt: skip
    count = {meth: min(5, sum(m.method == meth for m in done)) for meth in BO}
    n = sum(count.values())
    if n == 10:
        return n, "all 10 runs banked"
    each = ", ".join(f"{k} {v} of 5" for k, v in count.items())
    return n, f"{n} of 10 runs banked ({each})"


def claim1_by_reading(results: store.Store) -> list[tuple[str, str, str, str]]:
    """(reading, the oracle's episode at 0: its expectation's and one run's median [95%],
    claim 1's comparison, verdict) under the default reading and literal."""
    claim = next(c for c in report.CLAIMS if c.number == 1)
    out = []
    for name in (DEFAULT_READING, LITERAL):
        reading = readings.get(name)
        o = report._compared_claim(results, claim, "paper", reading)
        line = next((d for d in o.details if d.startswith("- maze8 time")), "")
        line = line.removeprefix("- maze8 time: ").split(" → ")[0]  # the verdict has a column
        floor = oracle.oracle_for(resolve("maze8", "base", "paper", None, reading))
        med, low, high = oracle.passage_cells(floor.first_passage)
        expected = floor.first_threshold_episode
        at = f"{'never' if expected is None else expected} (expected)"
        at += f"; one run {med} [{low}, {high}]"
        out.append((name, at, line or "runs missing", str(o.verdict)))
    return out


HEAD1 = ["reading", "oracle at 0 after (episodes)", "claim 1: episodes to 0, one-step vs base",
         "verdict"]  # fmt: skip


def literal_block(
    where: Path, results: store.Store, claim1: list[tuple[str, str, str, str]]
) -> str:
    """docs/results.md's fig5.5 under `literal`: claim 1 per reading (``claim1_by_reading``),
    the compare table, the figure (once both methods have a run)."""
    n, state = literal_state(results)
    if n == 0:
        return (
            f"No fig5.5 run under `{LITERAL}` is banked yet (0 of 10); make them with "
            f"`practice run fig5.5 --profile paper --reading {LITERAL} --seeds 5`."
        )
    rows = [[f"`{r}`", at, line, v] for r, at, line, v in claim1]
    parts = [
        f"fig5.5 at the paper profile under `{LITERAL}` (ε = 0.99^episode, the thesis's "
        f"words read literally) beside the default reading: {state}. Claim 1's rule, "
        "declared before these runs, judged under each reading on its own runs:",
        "",
        "```bash",
        f"practice report --results-dir {where} --profile paper --reading {LITERAL}",
        "```",
        "",
        markdown.table(HEAD1, rows).strip(),
        "",
        "The oracle is the optimal policy under the reading's ε and move cap "
        "(`practice oracle fig5.5 --profile paper --reading literal`): the episode at which "
        "its expected return's 10-episode mean reaches 0, and, over 1,000 simulated runs, "
        "when one run's own mean first does (median [the range of 95% of runs]). A seed's "
        "episodes to 0 is a first passage like the latter: where seeds sit inside the "
        "oracle's own range, their time to threshold is the ε schedule's more than the "
        "method's.",
        "",
    ]
    for methods in (BO, ("base",), ("one-step",)):
        args = ("compare", *methods, "--env", "maze8", "--profile", "paper", "--reading",
                DEFAULT_READING, "--reading", LITERAL, "--results-dir", str(where))  # fmt: skip
        r = practice(*args, "--format", "markdown")
        if r.returncode == 0:
            parts += ["```bash", "practice " + " ".join(args), "```", "", r.stdout.strip(), ""]
            break
    png = OUT / f"fig5.5-{LITERAL}.png"
    if png.exists():
        parts += [
            "```bash",
            f"practice plot fig5.5 --profile paper --reading {LITERAL} --results-dir {where}",
            "```",
            "",
            f"![fig5.5 at the paper profile under {LITERAL}](evidence/paper/{png.name})",
        ]
    return "\n".join(parts)


def maze16_profile(results: store.Store) -> str:
    """The profile fig5.10's 16x16 panel is shown and compared at: paper once issue 38's
    15 runs are banked, quick until then."""
    done = {(m.env, m.method, m.profile, m.seed) for m in results.manifests()
            if m.status == "done" and m.reading == DEFAULT_READING}  # fmt: skip
    complete = all((*k, seed) in done for k in MAZE16_PAPER for seed in range(5))
    return "paper" if complete else "quick"


def readme_block(where: Path, results: store.Store, claim1: list[tuple[str, str, str, str]]) -> str:
    """The README's maze results at the thesis's budgets: the verdicts of the maze
    claims, fig5.5 with its command, links to the rest (docs/results.md)."""
    done = [m for m in results.manifests() if m.status == "done" and m.reading == "eps-per-step"]
    count = {k: sum((m.env, m.method, m.profile) == k for m in done) for k in WANTED}
    n = sum(min(5, c) for c in count.values())
    short = ", ".join(f"{e}/{m} ({count[(e, m, p)]} of 5 seeds)" for e, m, p in WANTED
                      if count[(e, m, p)] < 5)  # fmt: skip
    want = 5 * len(WANTED)
    state = f"complete, all {n}" if n >= want else f"in progress, {n} of {want}"
    n16 = sum(min(5, sum((m.env, m.method, m.profile) == k for m in done)) for k in MAZE16_PAPER)
    panel = maze16_profile(results)
    rows, final = [], ""
    for c in report.assess(results):
        if c.claim.number in JUDGED:
            rows.append(
                [c.claim.number, c.claim.figure.replace("+", ", "), c.claim.words, str(c.verdict)]
            )
        if c.claim.final_seeds and "; final: " in c.outcome.context:
            final = (
                f"Claim {c.claim.number}'s verdict rests on the {c.claim.final_seeds} seeds "
                "declared for it before their runs: it is final under its unchanged rule. "
            )
    parts = [
        f"**Maze, at the thesis's budgets** ({state} runs of issue 17 banked in `{where}`, "
        f"default reading; fig5.10's 16x16 panel at the {panel} profile). "
        f"`practice report --results-dir {where}` judges:",
        "",
        markdown.table(["claim", "figure", "the thesis says", "verdict"], rows),
        "",
    ]
    if n16 < 5 * len(MAZE16_PAPER):
        final += (
            f"fig5.10's 16x16 panel at the thesis's budget (issue 38): {n16} of "
            f"{5 * len(MAZE16_PAPER)} runs banked so far (iterative, one-step and base, seeds "
            "0-4; each is longer than a working session on a 2-core CPU, as `practice run "
            "fig5.10 --env maze16 --profile paper --seeds 5 --dry-run` estimates, so they are "
            "made across sessions, or on a borrowed GPU by `benchmarks/gpu_maze16.sh`); until "
            "all are banked, claim 4's 16x16 half is judged at quick, as its verdict says."
        )
    if final:
        parts += [final, ""]
    if (OUT / "fig5.5.png").exists():
        parts += [f"`practice plot fig5.5 --results-dir {where}` (maze8, base against one-step; "
                  "the dashed line is the optimal policy under the same ε):", "",
                  f"![fig5.5 from {where}](docs/evidence/paper/fig5.5.png)", ""]  # fmt: skip
    if short:
        parts += [f"Short of 5 seeds so far: {short}.", ""]
    n, lit_state = literal_state(results)
    if n:
        lit = claim1[1][3]
        parts += [
            f"Under `{LITERAL}` (ε = 0.99^episode) fig5.5 at paper has {lit_state}; claim 1 "
            f"under it: **{lit}** ([both readings](docs/results.md#fig55-under-literal)). "
            "fig5.10, fig6.1, the oracle and the compare tables: "
            "[docs/results.md](docs/results.md#the-paper-profile-issue-17).",
            "",
        ]
    return "\n".join(parts)


def main() -> None:
    where = Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else ROOT / "evidence" / "paper"
    if where.is_relative_to(ROOT):  # the page names the store as a reader's checkout has it
        where = where.relative_to(ROOT)
    OUT.mkdir(parents=True, exist_ok=True)
    for fig in FIGURES:
        r = practice("plot", fig, "--results-dir", str(where), "--figures-dir", str(OUT))
        print(r.stdout.strip() or r.stderr.strip())
    r = practice("plot", "fig5.5", "--profile", "paper", "--reading", LITERAL,
                 "--results-dir", str(where), "--figures-dir", str(OUT))  # fmt: skip
    print(r.stdout.strip() or r.stderr.strip())
    tables = []
    results = store.Store(ROOT / where)
    for env, profile in (COMPARED | {"maze16": maze16_profile(results)}).items():
        missing = ""
        for methods in (["base", "one-step", "iterative"], ["base", "one-step"], ["base"]):
            r = practice("compare", *methods, "--env", env, "--profile", profile,
                         "--results-dir", str(where), "--format", "markdown")  # fmt: skip
            if r.returncode == 0:
                break
            missing = missing or r.stderr.strip().removeprefix("error: ")
        table = r.stdout.strip() if r.returncode == 0 else ""
        tables.append(table + (f"\n\n*{env}: {missing}*" if missing else ""))
    claim1 = claim1_by_reading(results)  # the report's claim 1 under both readings, once
    block = readme_block(where, results, claim1)
    README.write_text(markdown.splice(README.read_text(), "paper gallery", block))
    text = PAGE.read_text()
    text = markdown.splice(text, "paper compare", "\n\n".join(tables))
    text = markdown.splice(text, "paper runs", runs_table(results))
    text = markdown.splice(text, "paper literal", literal_block(where, results, claim1))
    PAGE.write_text(text)
    r = practice("report", "--results-dir", str(where), "--output", str(OUT / "report.md"))
    print(r.stdout.strip() or r.stderr.strip())
    print(f"wrote {PAGE.relative_to(ROOT)} and {OUT.relative_to(ROOT)}/")


if __name__ == "__main__":
    main()
