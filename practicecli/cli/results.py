"""`practice readings`, `oracle` and `plot`: the readings of the thesis's open settings,
the optimal policy under each, and the figures drawn from the store. Each command
parses, calls and renders (`compare`, `aggregate` and `report` are in ``verdicts``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from practicecli.cli.common import (
    PROFILE_HELP,
    FormatOpt,
    Profile,
    ReadingOpt,
    ResultsDir,
    SetOpt,
    app,
    check_counts,
    check_format,
    check_profile,
    emit_table,
    err,
    evidence_hint,
    existing_store,
    handle,
    out,
    reading_of,
)
from practicecli.errors import PracticeError, UsageError
from practicecli.results import store
from practicecli.specs import readings
from practicecli.specs.overrides import parse_overrides
from practicecli.thesis import experiments

if TYPE_CHECKING:  # imported where used: matplotlib and scipy cost a second per command
    pass


@app.command("readings", short_help="The named readings of the thesis's open settings.")
@handle
def list_readings(
    results_dir: Annotated[
        Path | None,
        typer.Option(
            "--results-dir",
            help="Also print the study's evidence tables for the runs in this store "
            "(e.g. evidence/readings).",
        ),
    ] = None,
    profile: Annotated[str, typer.Option("--profile", help="The study's profile.")] = "quick",
    fmt: FormatOpt = "table",
) -> None:
    """Every named reading of the thesis's open settings: its overrides, why it is
    plausible, and the passage it rests on (docs/readings.md has the evidence)."""
    check_format(fmt)
    if results_dir is not None and fmt != "table":
        raise UsageError(f"--format {fmt}: the study's tables (--results-dir) are markdown")
    if fmt != "table" and results_dir is None:
        records = [
            {"name": r.name, "default": r.name == readings.DEFAULT_READING,
             "overrides": dict(r.overrides), "applies_to": list(r.envs), "why": r.why,
             "passage": r.passage}
            for r in readings.READINGS.values()
        ]  # fmt: skip
        body = [
            [f"{r.name}{' (default)' if r.name == readings.DEFAULT_READING else ''}",
             r.describe_overrides(), ", ".join(r.envs), r.why, r.passage]
            for r in readings.READINGS.values()
        ]  # fmt: skip
        headers = ["reading", "overrides", "applies to", "why", "passage"]
        emit_table("Readings", headers, body, fmt, records=records)
        return
    if results_dir is not None:
        from practicecli.thesis import evidence

        check_profile(profile)
        sys.stdout.write(
            evidence.tables(existing_store(results_dir, "--results-dir"), "maze8", profile)
        )
        return
    for r in readings.READINGS.values():
        default = " (default)" if r.name == readings.DEFAULT_READING else ""
        out.print(f"{r.name}{default}", markup=False, highlight=False, style="bold")
        out.print(f"  overrides: {r.describe_overrides()}", markup=False, highlight=False)
        out.print(f"  applies to: {', '.join(r.envs)}", markup=False, highlight=False)
        out.print(f"  why: {r.why}", markup=False, highlight=False)
        out.print(f"  passage: {r.passage}", markup=False, highlight=False)
        out.print("")


@app.command("oracle", short_help="The optimal policy's return under a reading's ε and cap.")
@handle
def oracle_cmd(
    target: Annotated[
        str, typer.Argument(metavar="TARGET", help="A maze figure id, e.g. fig5.5 or fig5.10.")
    ],
    profile: Profile = "paper",
    reading: ReadingOpt = None,
    fmt: FormatOpt = "table",
    replicates: Annotated[
        int, typer.Option("--replicates", help="Monte Carlo runs per episode.")
    ] = 1_000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the simulation.")] = 0,
) -> None:
    """The optimal (shortest-path) policy acting ε-greedily under the reading's schedule
    and episode cap: its expected training return per episode, the first episode at
    which that expectation's 10-episode mean reaches the threshold (where a method's
    expected curve can first), and, over the replicates, when one run's own noisy mean
    first does (median and the range of 95% of runs)."""
    from practicecli.envs import registry
    from practicecli.specs.profiles import resolve
    from practicecli.thesis import oracle

    check_format(fmt)
    check_counts(("--replicates", replicates))
    fig = experiments.get_figure(target)
    envs = [p.env for p in fig.panels if registry.is_grid(p.env)]
    if not envs:
        mazes = [
            f.id
            for f in experiments.FIGURES.values()
            if f.kind == "reward" and any(registry.is_grid(p.env) for p in f.panels)
        ]
        raise UsageError(f"{target}: not a maze figure (valid: {', '.join(mazes)})")
    r = reading_of(reading)
    curves = {}
    for env in dict.fromkeys(envs):
        spec = resolve(env, "base", check_profile(profile), None, r)
        curves[env] = oracle.oracle_for(spec, experiments.THRESHOLDS[env], replicates, seed)
    if fmt == "json":
        sys.stdout.write(json.dumps({e: c.as_json() for e, c in curves.items()}) + "\n")
        return
    marks = [1, 10, 50, 100, 300]
    rows: list[tuple[str, list[str]]] = [
        ("shortest path (moves)", [str(c.shortest_path) for c in curves.values()]),
        ("best return", [f"{c.best_return:g}" for c in curves.values()]),
        ("move cap", [str(c.cap) for c in curves.values()]),
        ("expected curve at threshold", [
            "never" if c.first_threshold_episode is None else str(c.first_threshold_episode)
            for c in curves.values()
        ]),
        ("one run at threshold, median [95%]", [
            _passage_cell(oracle.passage_cells(c.first_passage)) for c in curves.values()
        ]),
    ]  # fmt: skip
    for m in marks:
        rows.append((f"E[return], episode {m}", [
            f"{c.expected_return[m - 1]:.1f}" if m <= len(c.expected_return) else "-"
            for c in curves.values()
        ]))  # fmt: skip
    title = f"Oracle, {target} (reading {r.name}, profile {profile})"
    emit_table(title, ["", *curves], [[label, *cells] for label, cells in rows], fmt)
    out.print(
        f"{replicates:,} replicates per episode; threshold on the {oracle.WINDOW}-episode mean",
        markup=False,
    )


def _passage_cell(cells: list[str]) -> str:
    """'119 [101, 136]', or 'never' when no run reached it, as a table cell."""
    if all(c == "never" for c in cells):
        return "never"
    return "{} [{}, {}]".format(*cells)


@app.command(short_help="Draw figures and tables from the store (PNG, PDF, .md).")
@handle
def plot(
    targets: Annotated[list[str], typer.Argument(metavar="TARGET", help="Figure ids, or all.")],
    results_dir: ResultsDir = Path("results"),
    figures_dir: Annotated[Path, typer.Option("--figures-dir", help="Where to write.")] = Path(
        "figures"
    ),
    profile: Annotated[str | None, typer.Option("--profile", help=PROFILE_HELP)] = None,
    reading: ReadingOpt = None,
    set_: SetOpt = None,
    estimator: Annotated[
        str,
        typer.Option(
            "--estimator", help="Reward curves: mean (the thesis's, default), median or iqm."
        ),
    ] = "mean",
    seed_lines: Annotated[
        bool,
        typer.Option("--seed-lines", help="Reward curves: a faint line per seed under them."),
    ] = False,
    replace: Annotated[
        bool,
        typer.Option(
            "--replace", help="Replace files drawn from another store or profile (else refused)."
        ),
    ] = False,
) -> None:
    """Draw figures and tables from the runs in the store (PNG and PDF, with a sidecar
    NAME.md saying what they were drawn from), under one reading. Files of a reading other
    than the default are named fig-READING; another look says so too (fig5.5-median-seeds).
    A file drawn from another store or profile is not replaced unless --replace."""
    from practicecli.results.stats import ESTIMATORS

    if estimator not in ESTIMATORS:
        raise UsageError(f"--estimator {estimator}: unknown (valid: {', '.join(ESTIMATORS)})")
    if profile is not None:
        check_profile(profile)
    if figures_dir.exists() and not figures_dir.is_dir():
        raise UsageError(f"--figures-dir {figures_dir}: is a file, not a directory")
    from practicecli.look import figures, origin

    overrides = parse_overrides(set_ or [])
    figs = experiments.expand_targets(targets)
    results = store.Store(results_dir)
    results.check_schema()
    failed, code = [], 1
    hint = evidence_hint(results_dir).removesuffix("; ")  # a fresh clone: the banked runs
    for fig in figs:
        try:
            look = origin.Look(estimator, seed_lines, replace)
            drawn = figures.draw(
                fig, results, figures_dir, profile, overrides, reading=reading_of(reading),
                look=look,
            )  # fmt: skip
        except PracticeError as exc:
            failed.append(fig.id)
            code = max(code, exc.exit_code)
            alone = f" ({hint})" if hint and len(figs) == 1 else ""
            err.print(f"error: {exc}{alone}", markup=False, soft_wrap=True)
            continue
        files = ", ".join(str(p) for p in drawn.files)
        prof = f" (profile {drawn.profile})" if drawn.profile else ""
        out.print(f"{fig.id}{prof}: {files}", markup=False)
    if failed:
        if len(figs) > 1:
            err.print(
                f"{len(failed)} of {len(figs)} could not be drawn: {', '.join(failed)}",
                markup=False,
                soft_wrap=True,
            )
        if hint and len(figs) > 1:
            err.print(hint, markup=False, soft_wrap=True)
        raise typer.Exit(code)  # 2 where a figure was refused as a usage error
