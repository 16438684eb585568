"""Issue 37's state from the banked Atari runs, into the documentation.

    python benchmarks/atari_results.py [STORE] [--redraw]   # STORE: default evidence/atari100k

Counts what is banked against what the issue asks for (the runs of fig5.7-5.9, fig5.12
and fig5.13 at the quick profile, seeds 0-4, and the sensitivity arm's 3 seeds: 53 runs),
and writes, from the store alone:

- between ``<!-- atari runs: begin/end -->`` of docs/results.md: every banked run (its
  wall time and CPUs from the manifest, the practice and RL phases' own clocks, games,
  the mean raw score of the last 100 training games, the final evaluation's mean) and
  what is left, per arm;
- every figure of issue 37 whose runs are all banked (5 seeds of each of its arms), drawn
  by ``practice plot FIG --results-dir STORE --profile quick`` into
  docs/evidence/atari100k/ unless it is drawn from all of them already (``--redraw``:
  every one, after a change to the figures' code); between ``<!-- atari figures: begin/end -->`` of
  docs/results.md each with its command, and what the others still lack;
- between ``<!-- atari gallery: begin/end -->`` of the README: how many runs are banked,
  the verdicts of claims 2, 3, 5 and 6, the project's 100k question per game, as
  ``practice report`` judges them, and the drawn figures side by side.

Nothing is typed in by hand.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from practicecli.results import markdown, store
from practicecli.thesis import atari100k, experiments

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "results.md"
README = ROOT / "README.md"
SEEDS = 5
FIGURES = ("fig5.8", "fig5.7", "fig5.9", "fig5.12", "fig5.13")
GALLERY = ("fig5.8", "fig5.7", "fig5.9", "fig6.2", "fig5.12", "fig5.13")  # all six, in order
DRAWN = ROOT / "docs" / "evidence" / "atari100k"
ARM = ("breakout", "one-step-practice4x")  # the sensitivity arm
JUDGED = (2, 3, 5, 6)  # the Atari claims (claim 7's Breakout half: with fig6.1, in one report)


def wanted() -> dict[tuple[str, str], int]:
    """(game, method) -> seeds the issue asks for, figure by figure."""
    out: dict[tuple[str, str], int] = {}
    for fig in FIGURES:
        for key in experiments.FIGURES[fig].run_keys():
            out.setdefault(key, SEEDS)
    out[ARM] = atari100k.SENSITIVITY_SEEDS
    return out


def banked(results: store.Store) -> dict[tuple[str, str], list[store.Manifest]]:
    """The finished quick runs of each wanted (game, method), seeds below the count asked."""
    want = wanted()
    out: dict[tuple[str, str], list[store.Manifest]] = {k: [] for k in want}
    for m in results.manifests():
        key = (m.env, m.method)
        if m.status == "done" and m.profile == "quick" and key in want and m.seed < want[key]:
            out[key].append(m)
    return {k: sorted(v, key=lambda m: m.seed) for k, v in out.items()}


def cpus(m: store.Manifest) -> str:
    """The CPUs of a run's sessions, each once, with its family and model where the
    session recorded them (sessions since 2026-12-24)."""
    named = [str(s.get("cpu", "?")) + (f", {s['cpu_id']}" if s.get("cpu_id") else "")
             for s in m.sessions]  # fmt: skip
    return " and ".join(dict.fromkeys(named)) or "not recorded"


def run_row(m: store.Manifest) -> list[object]:
    assert m.dir is not None
    rows = store.RunDir(m.dir).episodes()
    train = rows[rows["kind"] == "train"]
    evals = rows[rows["kind"] == "eval"]["return"].to_numpy(dtype=float)
    wall = m.counters.phase_wall_s or {}
    practice = sum(v for k, v in wall.items() if k in ("collect", "practice"))
    last = train["return"].to_numpy(dtype=float)[-100:]
    return [
        m.env, m.method, m.seed, markdown.clock(m.wall_s), cpus(m),
        markdown.clock(practice) if practice else "-", markdown.clock(wall.get("train", 0.0)),
        len(train),
        f"{last.mean():.2f}" if len(last) else "-",
        f"{evals.mean():.2f} ({len(evals)})" if len(evals) else "-",
    ]  # fmt: skip


def counts(results: store.Store) -> tuple[int, int, dict[tuple[str, str], list[store.Manifest]]]:
    have = banked(results)
    n = sum(len(v) for v in have.values())
    return n, sum(wanted().values()), have


def runs_block(results: store.Store) -> str:
    n, total, have = counts(results)
    rows = [run_row(m) for ms in have.values() for m in ms]
    headers = ["game", "method", "seed", "wall time", "CPU", "collect + practice", "RL + eval",
               "games", "last-100 mean", "eval mean (games)"]  # fmt: skip
    left = []
    for (g, m), want in wanted().items():
        missing = sorted(set(range(want)) - {r.seed for r in have[(g, m)]})
        if missing:
            left.append(f"{g}/{m} seed{'s' if len(missing) > 1 else ''} "
                        + ", ".join(map(str, missing)))  # fmt: skip
    parts = [
        f"**{n} of {total} runs banked** in `evidence/atari100k` (the runs of fig5.7-5.9, "
        f"fig5.12 and fig5.13, seeds 0-{SEEDS - 1}, and the sensitivity arm "
        f"`{ARM[1]}` on {ARM[0]}, seeds 0-{atari100k.SENSITIVITY_SEEDS - 1}). "
        + (f"Left: {'; '.join(left)}." if left else "Complete."),
        "",
        "Every banked run (`python benchmarks/atari_results.py`, from each run's manifest "
        "and rows; the phases' times are their own clocks, the wall time the run's across "
        "its sessions; one torch thread each, mostly two runs side by side on 2 cores):",
        "",
        markdown.table(headers, rows),
    ]
    return "\n".join(parts)


def figure_runs(have: dict[tuple[str, str], list[store.Manifest]], fig: str) -> tuple[int, int]:
    """(runs banked, runs wanted) of one figure's arms."""
    keys = experiments.FIGURES[fig].run_keys()
    return sum(min(len(have.get(k, [])), SEEDS) for k in keys), SEEDS * len(keys)


def what(fig: str) -> str:
    """A figure's games and methods, in a few words."""
    keys = experiments.FIGURES[fig].run_keys()
    games = " and ".join(dict.fromkeys(g.capitalize() for g, _ in keys))
    if fig == "fig6.2":
        return f"{games} one-step, conv-3 after practice and after RL"
    return f"{games}, {', '.join(dict.fromkeys(m for _, m in keys))}"


def drawn_from_all(fig: str) -> bool:
    """Whether DRAWN holds ``fig`` drawn from 5 seeds of each of its arms (its sidecar's
    seeds row; fig6.2 is drawn from the one-step runs, base's are its reference)."""
    sidecar = DRAWN / f"{fig}.md"
    if not sidecar.exists() or not (DRAWN / f"{fig}.png").exists():
        return False
    seeds = next((ln for ln in sidecar.read_text().splitlines() if ln.startswith("| seeds |")), "")
    keys = [("breakout", "one-step")] if fig == "fig6.2" else experiments.FIGURES[fig].run_keys()
    return all(f"{g}/{m} {SEEDS}" in seeds for g, m in keys)


def draw(
    results: store.Store, have: dict[tuple[str, str], list[store.Manifest]], redraw: bool
) -> list[str]:
    """Draw every complete figure into DRAWN (``practice plot``) that is not drawn from all
    its runs already (every one with ``redraw``: after a change to the figures' code);
    the complete ones."""
    done = [f for f in GALLERY if figure_runs(have, f)[0] == figure_runs(have, f)[1]]
    todo = [f for f in done if redraw or not drawn_from_all(f)]
    if todo:
        root = results.root.resolve()  # as the sidecars name it: from the repository root
        where = root.relative_to(ROOT) if root.is_relative_to(ROOT) else root
        cmd = [sys.executable, "-m", "practicecli", "plot", *todo, "--results-dir", str(where),
               "--profile", "quick", "--figures-dir", str(DRAWN.relative_to(ROOT))]  # fmt: skip
        subprocess.run(cmd, check=True, cwd=ROOT)
    return done


def figures_block(have: dict[tuple[str, str], list[store.Manifest]], done: list[str]) -> str:
    """docs/results.md's figures: each drawn one with its command, then what the rest lack."""
    parts = []
    for fig in done:
        n, _ = figure_runs(have, fig)
        table = f"; its table: [{fig}.md](evidence/atari100k/{fig}.md)" if fig == "fig6.2" else ""
        parts += [
            f"`practice plot {fig} --results-dir evidence/atari100k --profile quick` "
            f"({what(fig)}; {n} runs, 5 seeds each, 100k agent steps{table}):",
            "",
            f"![{fig} from evidence/atari100k](evidence/atari100k/{fig}.png)",
            "",
        ]
    rest = [f"{f} ({what(f)}: {'{} of {}'.format(*figure_runs(have, f))} runs banked)"
            for f in GALLERY if f not in done]  # fmt: skip
    if rest:
        parts.append("Drawn when all their runs are banked: " + "; ".join(rest) + ".")
    return "\n".join(parts).rstrip()


def gallery(done: list[str]) -> str:
    """The README's figures, two to a row, each under its name (paths from the root)."""
    names = [f"{f}: {what(f)}" for f in done]
    cells = [f"![{f} from evidence/atari100k](docs/evidence/atari100k/{f}.png)" for f in done]
    if len(done) % 2:
        names, cells = [*names, ""], [*cells, ""]
    lines = []
    for i in range(0, len(cells), 2):
        lines.append(f"| {names[i]} | {names[i + 1]} |")
        if i == 0:
            lines.append("| --- | --- |")
        lines.append(f"| {cells[i]} | {cells[i + 1]} |")
    return "\n".join(lines)


HEADING = "## Atari at 100k agent steps (issue 37)"  # docs/results.md's section


def heading(complete: bool) -> str:
    return HEADING if complete else f"{HEADING}: in progress"


def anchor(complete: bool) -> str:
    """The section's anchor as mkdocs (and GitHub) make it from ``heading``."""
    words = re.sub(r"[^a-z0-9 -]", "", heading(complete)[3:].lower())
    return re.sub(r" +", "-", words.strip())


def readme_block(results: store.Store, done: list[str] | None = None) -> str:
    from practicecli.thesis import report

    n, total, _ = counts(results)
    section = atari100k.question_lines(results)  # the report's own section
    answers = []
    for game in atari100k.GAMES:
        line = next((ln for ln in section if ln.startswith(f"- {game}:")), "")
        verdict = re.search(r"→ \*\*(.+?)\*\*$", line)
        if verdict:
            answers.append(f"{game} **{verdict.group(1)}**")
        else:
            answers.append(f"{game}: runs missing")
    rows = [[c.claim.number, c.claim.figure.replace("+", ", "), c.claim.words, str(c.verdict)]
            for c in report.assess(results) if c.claim.number in JUDGED]  # fmt: skip
    return "\n".join([
        "**Atari, at 100k agent steps** (the `quick` profile: the Atari 100k benchmark's "
        "budget, 1/20 of the thesis's; [what 100k can and cannot show](docs/atari100k.md)). "
        + (f"All {total} runs are banked" if n == total else f"{n} of the {total} runs are banked")
        + f" in `evidence/atari100k` ([which](docs/results.md#{anchor(n == total)})). "
        "`practice report --results-dir evidence/atari100k` judges the Atari claims, "
        "inconclusive at this budget as declared:",
        "",
        markdown.table(["claim", "figure", "the thesis says", "verdict"], rows),
        "The project's own question, whether one-step practice raises DQN's score at 100k "
        f"steps: {'; '.join(answers)}. Our scores sit beside Random, Human, Dopamine's DQN, "
        "DER, DrQ(ε) and SPR in the report's anchors table.",
        *(["", "Drawn from `evidence/atari100k` by `practice plot FIG --results-dir "
           "evidence/atari100k --profile quick` "
           + ("(all six figures of the Atari half):" if n == total else
              "(each figure once all its runs are banked; "
              "[the others](docs/results.md#atari-figures)):"), "", gallery(done)]
          if done else []),
    ])  # fmt: skip


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    where = Path(args[0]) if args else ROOT / "evidence" / "atari100k"
    results = store.Store(where)
    np.seterr(all="ignore")
    have = banked(results)
    done = draw(results, have, "--redraw" in sys.argv)
    n, total, _ = counts(results)
    page = PAGE.read_text().replace(f"\n{heading(False)}\n", f"\n{heading(n == total)}\n")
    page = markdown.splice(page, "atari runs", runs_block(results))
    PAGE.write_text(markdown.splice(page, "atari figures", figures_block(have, done)))
    README.write_text(
        markdown.splice(README.read_text(), "atari gallery", readme_block(results, done))
    )
    print(f"{n} of {total} runs banked; wrote {PAGE.relative_to(ROOT)} and README.md")


if __name__ == "__main__":
    main()
