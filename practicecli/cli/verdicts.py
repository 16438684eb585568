"""`practice compare`, `aggregate` and `report`: what the store's runs say about the methods
and the thesis's claims. Each command parses, calls and renders."""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from practicecli.cli.common import (
    PROFILE_HELP,
    TABLE_FORMATS,
    PlainTable,
    ReadingOpt,
    ResultsDir,
    SetOpt,
    app,
    check_format,
    check_output_file,
    check_profile,
    err,
    evidence_hint,
    handle,
    out,
    reading_of,
)
from practicecli.errors import PracticeError, UsageError
from practicecli.results import files, markdown, store
from practicecli.specs import readings
from practicecli.specs.config import METHODS
from practicecli.specs.overrides import parse_overrides
from practicecli.thesis import experiments

if TYPE_CHECKING:  # imported where used: matplotlib and scipy cost a second per command
    from practicecli.thesis import analysis


def _metrics_rows(metrics: list[analysis.MethodMetrics]) -> list[dict[str, Any]]:
    rows = []
    for m in metrics:
        t = m.time_to_threshold
        rows.append(
            {
                "env": m.env,
                "method": m.method,
                "reading": m.reading,
                "seeds": m.seeds,
                f"to_threshold_median_{m.time_unit.replace(' ', '_')}": _num(t.median),
                "to_threshold_ci_low": _num(t.low),
                "to_threshold_ci_high": _num(t.high),
                "reached_fraction": t.reached,
                **(
                    {
                        "stays_above_from_median": _num(m.stay_time.median),
                        "stays_above_ci_low": _num(m.stay_time.low),
                        "stays_above_ci_high": _num(m.stay_time.high),
                        "stays_above_fraction": m.stay_time.reached,
                    }
                    if m.stay_time is not None
                    else {}
                ),
                "final_mean": m.final_mean,
                "final_ci_low": m.final_low,
                "final_ci_high": m.final_high,
                "auc_mean_return": m.auc,
                "iqm_final": m.iqm_final,
                "p_improvement_vs_first": m.poi,
                "p_improvement_ci_low": m.poi_low,
                "p_improvement_ci_high": m.poi_high,
                "env_interactions": m.env_interactions,
                "env_steps": m.env_steps,
                **(
                    {
                        "eval_to_threshold_median": _num(m.eval_time_to_threshold.median),
                        "eval_to_threshold_ci_low": _num(m.eval_time_to_threshold.low),
                        "eval_to_threshold_ci_high": _num(m.eval_time_to_threshold.high),
                        "eval_reached_fraction": m.eval_time_to_threshold.reached,
                    }
                    if m.eval_time_to_threshold is not None
                    else {}
                ),
            }
        )
    return rows


def _episodes(v: float) -> str:
    """An episode count as a median or interval bound gives it: whole where it is whole,
    else to one decimal (the median of an even number of seeds is often a half: 30.5,
    which ``:.0f`` would print as 30 and the report as 30.5)."""
    text = f"{v:.1f}"
    return text.removesuffix(".0")


def _fmt_stay(t: Any, seeds: int = 2) -> str:
    """The secondary metric: from when the moving average stays at or above the
    threshold ('never' for a seed that ends below it)."""
    if t is None:
        return "-"

    def f(v: float) -> str:
        return "never" if v == float("inf") else _episodes(v)

    return f"{f(t.median)}{_ci(t.low, t.high, seeds, f)} ({t.reached:.0%} end above)"


def _num(v: float) -> float | str:
    return "inf" if v == float("inf") else v


def _fmt_time(t: Any, seeds: int = 2) -> str:
    def f(v: float) -> str:
        return "not reached" if v == float("inf") else _episodes(v)

    return f"{f(t.median)}{_ci(t.low, t.high, seeds, f)} ({t.reached:.0%} reached)"


@dataclass
class _Group:
    """One reading's runs in one environment: the methods that have runs (in the order
    named) and, for each named method without runs, the command that makes them (None
    where no figure runs that method in that environment)."""

    reading: readings.Reading
    runs: list[analysis.MethodRuns]
    missing: dict[str, str | None]


def _command_for(env: str, method: str, profile: str | None, r: readings.Reading) -> str | None:
    from practicecli.thesis import analysis

    hint = analysis.commands_for_runs([(env, method)], profile, [r])
    return hint.removeprefix("make them with ").strip("`") if hint.startswith("make") else None


def _find_compare_runs(
    results: store.Store,
    methods: list[str],
    env: str | None,
    profile: str | None,
    overrides: dict[str, str],
    reading_list: list[readings.Reading],
) -> dict[str, list[_Group]]:
    """Per environment where at least one named method has finished runs, one group
    per reading. An environment counts if any method has runs there; the others are
    marked missing in its table, with the command that makes them."""
    from practicecli.specs.config import ENVS
    from practicecli.specs.variants import VARIANTS
    from practicecli.thesis import analysis

    # a variant is compared only where it is defined (one-step-locked: the maze)
    defined = [e for e in ENVS if all(m not in VARIANTS or e in VARIANTS[m].envs for m in methods)]
    if env and env not in defined:
        raise UsageError(f"--env {env}: not every method named is defined there")
    envs = [env] if env else defined
    found: dict[str, list[_Group]] = {}
    for e in envs:
        fig = experiments.Figure(
            "compare", "compare", "reward", (experiments.Panel(e, tuple(methods)),)
        )
        groups = []
        labels: set[str] = set()
        for r in reading_list:
            if r.label_for(e) in labels:  # readings that leave this env alone: one group
                continue
            labels.add(r.label_for(e))
            fr = analysis.load_figure_runs(results, fig, profile, overrides, reading=r)
            runs = [fr.runs[(e, m)] for m in methods if (e, m) in fr.runs]
            missing = {
                m: _command_for(e, m, profile or fr.profiles[e], r)
                for m in methods
                if (e, m) not in fr.runs
            }
            groups.append(_Group(r, runs, missing))
        if any(g.runs for g in groups):
            found[e] = groups
    if not found:
        raise PracticeError(_nothing_found(results, methods, envs, env, profile, reading_list))
    return found


def _nothing_found(
    results: store.Store,
    methods: list[str],
    envs: list[str],
    env: str | None,
    profile: str | None,
    reading_list: list[readings.Reading],
) -> str:
    """No named method has runs anywhere: what the store holds, the banked evidence
    that has such runs, and the command that makes them (for the first environment
    that a figure runs them in, unless --env names one)."""
    from practicecli.thesis import analysis

    names = " ".join(f"--reading {r.name}" for r in reading_list)
    have = sorted({(m.env, m.profile) for m in results.manifests()})
    held = "; the store holds " + ", ".join(f"{e} ({p})" for e, p in have) if have else ""
    banked = evidence_hint(results.root, envs, methods)
    made = []
    for e in envs:
        for r in reading_list:
            hint = analysis.commands_for_runs([(e, m) for m in methods], profile, [r])
            if hint.startswith("make"):
                made.append(hint.removeprefix("make them with "))
        if made:
            break
    others = " (--env names another environment)" if made and not env and len(envs) > 1 else ""
    make = f"make them with {' and '.join(made)}{others}" if made else "no figure runs them"
    which = ", ".join(methods)
    where = f" on {env}" if env else ""
    return f"no finished runs of {which}{where} in {results.root} ({names}){held}; {banked}{make}"


@app.command(short_help="Compare methods: time to threshold, final return, IQM.")
@handle
def compare(
    methods: Annotated[
        list[str], typer.Argument(metavar="METHOD", help=f"Methods: {', '.join(METHODS)}.")
    ],
    env: Annotated[
        str | None, typer.Option("--env", help="An environment (default: every one with runs).")
    ] = None,
    results_dir: ResultsDir = Path("results"),
    profile: Annotated[str | None, typer.Option("--profile", help=PROFILE_HELP)] = None,
    fmt: Annotated[str, typer.Option("--format", help="table, markdown, json or csv.")] = "table",
    reading: Annotated[
        list[str] | None,
        typer.Option(
            "--reading",
            help="A reading (repeatable: readings side by side, rows per method and reading).",
        ),
    ] = None,
    set_: SetOpt = None,
) -> None:
    """Compare methods per environment: time to threshold, final return, AUC, IQM, P(>first).

    With several --reading, each reading's runs form their own group (never averaged
    together); P(> first) is against the first method under the same reading."""
    from practicecli.specs.variants import VARIANTS

    methods = list(dict.fromkeys(methods))  # `compare base base`: one row, not two
    for m in methods:
        if m not in METHODS and m not in VARIANTS:
            valid = ", ".join((*METHODS, *VARIANTS))
            raise UsageError(f"unknown method {m!r} (valid: {valid})")
    check_format(fmt, (*TABLE_FORMATS, "csv"))
    from practicecli.specs.config import ENVS
    from practicecli.thesis import analysis

    if env is not None and env not in ENVS:
        raise UsageError(f"--env {env}: unknown environment (valid: {', '.join(ENVS)})")
    if profile is not None:
        check_profile(profile)
    reading_list = [reading_of(r) for r in dict.fromkeys(reading or [None])]  # type: ignore[list-item]
    results = store.Store(results_dir)
    found = _find_compare_runs(
        results, methods, env, profile, parse_overrides(set_ or []), reading_list
    )
    metrics_by_env = {
        e: [
            [*analysis.compare_methods(g.runs, threshold=experiments.THRESHOLDS[e])]
            if g.runs
            else []
            for g in groups
        ]
        for e, groups in found.items()
    }
    if fmt in ("json", "csv"):
        all_rows: list[dict[str, Any]] = []
        for e, groups in found.items():
            for g, ms in zip(groups, metrics_by_env[e], strict=True):
                all_rows += _metrics_rows(ms)
                all_rows += [
                    {"env": e, "method": m, "reading": g.reading.label_for(e), "seeds": 0,
                     "missing": True, "command": cmd}
                    for m, cmd in g.missing.items()
                ]  # fmt: skip
        if fmt == "json":
            out.print_json(json.dumps(all_rows))
        else:
            import pandas as pd

            sys.stdout.write(pd.DataFrame(all_rows).to_csv(index=False))
        return
    for e, groups in found.items():
        _print_compare_table(e, groups, metrics_by_env[e], fmt)


def _ci(lo: float, hi: float, seeds: int, f: Any = lambda v: f"{v:.1f}") -> str:
    """' [lo, hi]', or a note where one seed gives no interval."""
    return f" [{f(lo)}, {f(hi)}]" if seeds > 1 else " (1 seed: no CI)"


def _print_compare_table(
    env: str, groups: list[_Group], metrics: list[list[analysis.MethodMetrics]], fmt: str
) -> None:
    first = next(g.runs[0] for g in groups if g.runs)
    prof = first.spec.profile
    thr = experiments.THRESHOLDS[env]
    window = "10-episode" if env in ("maze8", "maze16") else "100-episode"
    flat = [m for ms in metrics for m in ms]
    has_eval = any(m.eval_time_to_threshold is not None for m in flat)
    firsts = {ms[0].method for ms in metrics if ms}
    against = firsts.pop() if len(firsts) == 1 else "the first method shown"
    headers = [
        "method",
        "reading",
        "seeds",
        f"{flat[0].time_unit} to {thr:g} (median [95% CI])",
        *(["greedy eval to threshold"] if has_eval else []),
        f"stays >= {thr:g} from (secondary)",
        "final return [95% CI]",
        "AUC",
        "IQM final",
        f"P(> {against})",
        "interactions",
    ]
    body = []
    for g, ms in zip(groups, metrics, strict=True):
        for m in ms:
            body.append([
                m.method,
                m.reading,
                str(m.seeds),
                _fmt_time(m.time_to_threshold, m.seeds),
                *(
                    [_fmt_time(m.eval_time_to_threshold, m.seeds)
                     if m.eval_time_to_threshold else "-"]
                    if has_eval
                    else []
                ),
                _fmt_stay(m.stay_time, m.seeds),
                f"{m.final_mean:.1f}{_ci(m.final_low, m.final_high, m.seeds)}",
                f"{m.auc:.1f}",
                f"{m.iqm_final:.1f}",
                f"{m.poi:.2f}{_ci(m.poi_low, m.poi_high, m.seeds, lambda v: f'{v:.2f}')}",
                f"{m.env_interactions:.0f}",
            ])  # fmt: skip
        for method, cmd in g.missing.items():
            why = (
                f"missing: make it with `{cmd}`" if cmd else f"missing: no figure runs it on {env}"
            )
            body.append([method, g.reading.label_for(env), "0", why] + ["-"] * (len(headers) - 4))
    title = f"{env} (profile {prof}; threshold {thr:g} on the {window} moving average)"
    if fmt == "markdown":
        sys.stdout.write(f"**{title}**\n\n" + markdown.table(headers, body) + "\n")
    else:
        table = PlainTable(title=title)
        for h in headers:
            table.add_column(h)
        for row in body:
            table.add_row(*row)
        out.print(table)


@app.command(short_help="Write mean and 95% band over seeds as parquet.")
@handle
def aggregate(
    targets: Annotated[
        list[str] | None, typer.Argument(metavar="TARGET", help="Figure ids, or all.")
    ] = None,
    results_dir: ResultsDir = Path("results"),
    profile: Annotated[str | None, typer.Option("--profile", help=PROFILE_HELP)] = None,
    reading: ReadingOpt = None,
) -> None:
    """Write <results-dir>/aggregate/<figure>.parquet: mean and 95% band over seeds."""
    from practicecli.thesis import aggregate as agg

    if profile is not None:
        check_profile(profile)
    figs = experiments.expand_targets(targets or ["all"])
    results = store.Store(results_dir)
    results.check_schema()
    written, failed = agg.aggregate_figures(results, figs, profile, err, reading_of(reading))
    for path in written:
        out.print(str(path), markup=False)
    if failed and not written:
        raise typer.Exit(1)


@app.command(short_help="Judge each claim of the thesis (markdown or a web page).")
@handle
def report(
    results_dir: ResultsDir = Path("results"),
    output: Annotated[Path | None, typer.Option("--output", help="Write markdown here.")] = None,
    html: Annotated[
        Path | None,
        typer.Option(
            "--html",
            help="Write one self-contained web page here (figures embedded; no markdown "
            "on stdout unless --output is given too).",
        ),
    ] = None,
    profile: Annotated[str | None, typer.Option("--profile", help=PROFILE_HELP)] = None,
    reading: ReadingOpt = None,
) -> None:
    """A markdown report: each claim of the thesis with our numbers and a verdict."""
    if profile is not None:
        check_profile(profile)
    for path, flag in ((output, "--output"), (html, "--html")):
        if path is not None:
            check_output_file(path, flag)
    results = store.Store(results_dir)
    results.check_schema()
    try:
        _write_report(results, output, html, profile, reading)
    except PracticeError as exc:  # an empty store on a fresh clone: name the banked runs
        hint = evidence_hint(results_dir).removesuffix("; ")
        if not hint:
            raise
        raise type(exc)(f"{exc} ({hint})") from None


def _write_report(
    results: store.Store,
    output: Path | None,
    html: Path | None,
    profile: str | None,
    reading: str | None,
) -> None:
    from practicecli.thesis import report as rep

    if html is not None:
        from practicecli.bench import speed as bench
        from practicecli.look import html_report

        page = html_report.render(results, profile, reading_of(reading), bench.machine())
        files.write_text(html, page)
        out.print(f"wrote {html}", markup=False)
        if output is None:
            return
    text = rep.build_report(results, profile, reading_of(reading))
    if output is None:
        sys.stdout.write(text)
    else:
        files.write_text(output, text)
        out.print(f"wrote {output}", markup=False)
