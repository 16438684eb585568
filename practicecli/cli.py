"""The `practice` command line: a thin layer over experiments, engine, figures, analysis.

Every PracticeError becomes one line on stderr and its exit code (2 usage, 1 runtime)
in exactly one place, ``_handle``.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import functools
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from practicecli import analysis, costs, experiments, figures, interrupts, progress, readings, store
from practicecli.config import (
    COMPILE_MODES,
    METHODS,
    PRECISIONS,
    PROFILES,
    RunSpec,
    flatten,
    format_value,
    parse_overrides,
)
from practicecli.costs import rates_machine, worker_efficiency
from practicecli.errors import Interrupted, PracticeError, UsageError, disk_error, positive_int
from practicecli.progress import PlainReporter, RichReporter

app = typer.Typer(
    name="practice",
    help="Reproduce the figures and claims of the 'Practice' DQN thesis (Kancharla, 2019).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # docstrings reflow: a single line break is a space
)


class _Console(Console):
    def on_broken_pipe(self) -> None:
        """`practice show fig5.5 | head`: the reader closed the pipe, having what it
        wanted; not a run-time failure (rich's default exits 1)."""
        import os

        self.quiet = True
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        raise SystemExit(0)


out = _Console()
err = Console(stderr=True)


def _version(value: bool) -> None:
    if value:
        from practicecli import __version__

        out.print(f"practicecli {__version__}", markup=False, highlight=False)
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Reproduce the figures and claims of the 'Practice' DQN thesis (Kancharla, 2019)."""


def _plain_metavar(self: Any, ctx: Any) -> str | None:
    """Help screens: no type after a flag, and TEXT / N / PATH placeholders instead of
    Python's type names (`<bool>`, `<list[str]>`) that Typer >= 0.26 prints."""
    if getattr(self, "metavar", None) is not None:
        return str(self.metavar)
    if getattr(self, "is_flag", False):
        return None
    shown = str(self.display_type(ctx)).strip("<>")
    many = shown.startswith("list[") or getattr(self, "nargs", 1) != 1
    shown = shown.removeprefix("list[").removesuffix("]")
    word = {"int": "N", "float": "X", "path": "PATH", "bool": "", "str": "TEXT"}.get(shown, "TEXT")
    return f"{word}..." if many else word


try:  # a cosmetic hook into Typer's help rendering; without it help still works
    from typer.core import TyperArgument, TyperOption

    TyperOption.display_type_rich = _plain_metavar  # type: ignore[method-assign]
    TyperArgument.display_type_rich = _plain_metavar  # type: ignore[method-assign]
except (ImportError, AttributeError):  # pragma: no cover
    pass

F = TypeVar("F", bound=Callable[..., Any])


def _handle(func: F) -> F:
    """Turn a PracticeError into one line on stderr and its exit code."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except BrokenPipeError:  # `practice show fig5.5 | head`: the reader is done
            raise
        except PracticeError as exc:
            prefix = "" if isinstance(exc, Interrupted) else "error: "
            err.print(f"{prefix}{exc}", markup=False, highlight=False, soft_wrap=True)
            raise typer.Exit(exc.exit_code) from None
        except OSError as exc:  # a write outside any run (figures, tables, the store)
            err.print(f"error: {disk_error(exc, Path('.'))}", markup=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            err.print("interrupted; rerun the same command to continue", markup=False)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


ResultsDir = Annotated[Path, typer.Option("--results-dir", help="Results store.")]
Profile = Annotated[str, typer.Option("--profile", help=f"One of {', '.join(PROFILES)}.")]
DeviceOpt = Annotated[str, typer.Option("--device", help="auto, cpu or cuda.")]
PrecisionOpt = Annotated[str, typer.Option("--precision", help="fp32 or bf16.")]
CompileOpt = Annotated[
    str,
    typer.Option(
        "--compile", help="torch.compile the DQN update: auto (runs of 100,000+ RL steps), on, off."
    ),
]
ReadingOpt = Annotated[
    str | None,
    typer.Option(
        "--reading",
        help="How the thesis's open settings are read: a name from `practice readings` "
        "or a .toml file (default: the project's default reading).",
    ),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override a spec field, KEY=VALUE (repeatable); see `show`."),
]


def _profile(profile: str) -> str:
    if profile not in PROFILES:
        raise UsageError(f"--profile {profile}: unknown profile (valid: {', '.join(PROFILES)})")
    return profile


def _seeds(text: str) -> list[int]:
    return list(range(positive_int("--seeds", text, "a positive whole number N (seeds 0..N-1)")))


# -- list / show ---------------------------------------------------------------------------


def estimate_seconds(spec: RunSpec) -> float | None:
    return costs.estimate_seconds(spec)


def _fmt_duration(seconds: float | None) -> str:
    return progress.fmt_duration(seconds)


@app.command("list")
@_handle
def list_figures(profile: Profile = "paper") -> None:
    """Every figure and table id with its runs and an estimated cost per seed."""
    profile = _profile(profile)
    table = Table(title=f"Figures and tables (cost per seed, profile {profile}, 2-core CPU)")
    for col in ("id", "what", "runs", "est. cost / seed"):
        table.add_column(col)
    for fig in experiments.FIGURES.values():
        runs = (
            ", ".join(f"{e}/{m}" for e, m in fig.run_keys())
            if experiments.needs_runs(fig)
            else "none"
        )
        cost: float | None = 0.0
        if experiments.needs_runs(fig) and fig.kind == "reward":
            ests = [estimate_seconds(s) for s in fig.specs(profile)]
            cost = None if any(e is None for e in ests) else sum(e for e in ests if e is not None)
        elif experiments.needs_runs(fig):
            cost = None
        table.add_row(fig.id, fig.title, runs, _fmt_duration(cost))
    out.print(table)


@app.command()
@_handle
def show(
    target: Annotated[str, typer.Argument(metavar="TARGET", help="A figure id, e.g. fig5.5.")],
    profile: Profile = "paper",
    reading: ReadingOpt = None,
    set_: SetOpt = None,
) -> None:
    """Print the resolved spec of every run of TARGET, one `key = value` per line."""
    fig = experiments.get_figure(target)
    specs = fig.specs(_profile(profile), parse_overrides(set_ or []), _reading(reading))
    if not specs:
        out.print(f"# {fig.id}: needs no runs", markup=False)
    for spec in specs:
        out.print(
            f"# {fig.id} {spec.env.id}/{spec.method} config_hash={spec.config_hash}",
            markup=False,
        )
        for key, value in flatten(spec).items():
            out.print(f"{key} = {format_value(value)}", markup=False, highlight=False)
        out.print("")


def _reading(name: str | None) -> readings.Reading:
    return readings.get(name)


@app.command("readings")
@_handle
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
) -> None:
    """Every named reading of the thesis's open settings: its overrides, why it is
    plausible, and the passage it rests on (docs/readings.md has the evidence)."""
    if results_dir is not None:
        from practicecli import evidence

        _profile(profile)
        sys.stdout.write(
            evidence.tables(_existing_store(results_dir, "--results-dir"), "maze8", profile)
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


@app.command("oracle")
@_handle
def oracle_cmd(
    target: Annotated[
        str, typer.Argument(metavar="TARGET", help="A maze figure id, e.g. fig5.5 or fig5.10.")
    ],
    profile: Profile = "paper",
    reading: ReadingOpt = None,
    fmt: Annotated[str, typer.Option("--format", help="table or json.")] = "table",
    replicates: Annotated[
        int, typer.Option("--replicates", help="Monte Carlo runs per episode.")
    ] = 1_000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the simulation.")] = 0,
) -> None:
    """The optimal (shortest-path) policy acting ε-greedily under the reading's schedule
    and episode cap: its expected training return per episode, and the first episode at
    which its 10-episode mean reaches the threshold (the earliest any method can)."""
    from practicecli import oracle
    from practicecli.config import MAZE_ENVS, resolve

    if fmt not in ("table", "json"):
        raise UsageError(f"--format {fmt}: unknown (valid: table, json)")
    _check_counts(("--replicates", replicates))
    fig = experiments.get_figure(target)
    envs = [p.env for p in fig.panels if p.env in MAZE_ENVS]
    if not envs:
        mazes = [
            f.id
            for f in experiments.FIGURES.values()
            if f.kind == "reward" and any(p.env in MAZE_ENVS for p in f.panels)
        ]
        raise UsageError(f"{target}: not a maze figure (valid: {', '.join(mazes)})")
    r = _reading(reading)
    curves = {}
    for env in dict.fromkeys(envs):
        spec = resolve(env, "base", _profile(profile), None, r)
        curves[env] = oracle.oracle_for(spec, experiments.THRESHOLDS[env], replicates, seed)
    if fmt == "json":
        sys.stdout.write(json.dumps({e: c.as_json() for e, c in curves.items()}) + "\n")
        return
    table = Table(title=f"Oracle, {target} (reading {r.name}, profile {profile})")
    for col in ("env", "shortest path", "best return", "cap", "first episode at threshold"):
        table.add_column(col)
    marks = [1, 10, 50, 100, 300]
    for m in marks:
        table.add_column(f"E[return] ep {m}")
    for env, c in curves.items():
        first = "never" if c.first_threshold_episode is None else str(c.first_threshold_episode)
        cells = [
            f"{c.expected_return[m - 1]:.1f}" if m <= len(c.expected_return) else "-" for m in marks
        ]
        table.add_row(env, str(c.shortest_path), f"{c.best_return:g}", str(c.cap), first, *cells)
    out.print(table)
    out.print(
        f"{replicates:,} replicates per episode; threshold on the {oracle.WINDOW}-episode mean",
        markup=False,
    )


# -- run -------------------------------------------------------------------------------------


@app.command()
@_handle
def run(
    targets: Annotated[list[str], typer.Argument(metavar="TARGET", help="Figure ids, or all.")],
    seeds: Annotated[str, typer.Option("--seeds", help="Run seeds 0..N-1.")] = "1",
    profile: Profile = "paper",
    results_dir: ResultsDir = Path("results"),
    device: DeviceOpt = "auto",
    precision: PrecisionOpt = "fp32",
    compile_: CompileOpt = "auto",
    reading: ReadingOpt = None,
    set_: SetOpt = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="Print the plan only.")] = False,
    method: Annotated[
        list[str] | None, typer.Option("--method", help="Only these methods (repeatable).")
    ] = None,
    env: Annotated[
        list[str] | None, typer.Option("--env", help="Only these environments (repeatable).")
    ] = None,
    wait: Annotated[
        bool, typer.Option("--wait", help="Wait for runs another process holds (else skip).")
    ] = False,
    executor: Annotated[str, typer.Option("--executor", help="local (default) or ray.")] = "local",
    workers: Annotated[
        str,
        typer.Option(
            "--workers",
            envvar="PRACTICE_WORKERS",
            help="local: runs in N processes at once; auto: one per core for maze runs, "
            "one per 4 cores with Atari, one per GPU.",
        ),
    ] = "auto",
    threads_per_run: Annotated[
        int | None,
        typer.Option("--threads-per-run", help="torch threads per run (default: cores/workers)."),
    ] = None,
    address: Annotated[
        str | None, typer.Option("--address", help="ray: the cluster (default: a local one).")
    ] = None,
    cpus: Annotated[float, typer.Option("--cpus-per-run", help="ray: CPUs per run.")] = 1.0,
    gpus: Annotated[
        float, typer.Option("--gpus-per-run", help="ray: GPUs per run (fractions share one).")
    ] = 0.0,
    tensorboard: Annotated[
        Path | None,
        typer.Option(
            "--tensorboard",
            help="Write TensorBoard scalars live, one sub-directory per run "
            "(needs practicecli[tensorboard]).",
        ),
    ] = None,
) -> None:
    """Train every run that TARGETS need; finished runs are skipped, unfinished ones resumed.

    Ctrl-C or SIGTERM checkpoints and exits (130 / 143); rerun the same command to resume.
    """
    from practicecli import executors
    from practicecli.engine import resolve_device

    profile = _profile(profile)
    seed_list = _seeds(seeds)
    _check_precision(precision)
    _check_compile(compile_)
    if device not in ("auto", "cpu", "cuda"):
        raise UsageError(f"--device {device}: unknown (valid: auto, cpu, cuda)")
    overrides = parse_overrides(set_ or [])
    if precision != "fp32":
        overrides = {"precision": precision, **overrides}
    if compile_ != "auto":
        overrides = {"compile": compile_, **overrides}
    plan = experiments.plan_runs(
        targets, profile, overrides, seed_list, method, env, _reading(reading)
    )
    _check_layouts(plan)  # a malformed map is a usage error before anything is written
    results = store.Store(results_dir)
    todo = [spec for spec, seed in plan if not _is_done(results, spec, seed)]
    opts = _executor_options(
        executor, workers, threads_per_run, address, cpus, gpus, wait, device, todo
    )
    if tensorboard is not None:
        from practicecli import tblog

        tblog.writer_class()  # a one-line usage error if the extra is missing
        if tensorboard.exists() and not tensorboard.is_dir():
            raise UsageError(f"--tensorboard {tensorboard}: is a file, not a directory")
        opts = dataclasses.replace(opts, tensorboard=str(tensorboard))
    if dry_run:
        _print_plan(plan, results, opts.workers if opts.executor == "local" else 1)
        return
    # On Ray the workers resolve `auto` themselves (the driver may have no GPU).
    dev = resolve_device(device) if opts.executor == "local" else None
    if opts.address is not None:
        executors.check_address(opts.address)  # before the progress bars
    results.ensure_writable()
    n_workers = opts.workers if opts.executor == "local" else 1
    err.print(_plan_line(plan, results, n_workers, profile), markup=False, soft_wrap=True)
    summary: list[tuple[RunSpec, int, Any, float]] = []
    plain = not err.is_terminal  # a pipe, nohup, a CI log: rich would draw nothing
    bars = Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=err,
        transient=False,
        disable=plain,
    )
    with interrupts.deferred(), bars:
        overall = bars.add_task(f"runs ({profile})", total=len(plan))
        labels = [executors.label_of(spec, seed) for spec, seed in plan]
        reporters: dict[str, Any] = {
            label: PlainReporter(err, label) if plain else RichReporter(bars, overall, label)
            for label in labels
        }

        def done(spec: RunSpec, seed: int, result: Any, spent: float) -> None:
            reporter = reporters[executors.label_of(spec, seed)]
            reporter.close()
            if result.status == "locked":
                reporter.note(
                    f"skipped {reporter.label}: another process runs it ({result.holder}); "
                    "`practice status` shows it, `--wait` waits for it"
                )
            bars.advance(overall)
            summary.append((spec, seed, result, spent))
            if plain:
                err.print(
                    f"{len(summary)}/{len(plan)} runs: {reporter.label} {result.status}",
                    markup=False,
                    highlight=False,
                )

        where = str(dev) if dev is not None else device
        executors.execute(plan, results.root, where, opts, reporters.__getitem__, done)
    on = f"device {dev}" if dev is not None else f"Ray, device {device}"
    table = Table(title=f"Runs in {results_dir} (profile {profile}, {on})")
    table.add_column("run", no_wrap=True)
    for col in ("status", "episodes", "RL steps", "interactions", "return, last 10%", "wall"):
        table.add_column(col)
    for spec, seed, r, spent in summary:
        table.add_row(
            f"{spec.env.id}/{spec.method} s{seed}",
            r.status,
            str(r.episodes),
            str(r.env_steps),
            str(r.env_interactions),
            "-" if r.final_return is None else f"{r.final_return:.1f}",
            _fmt_duration(spent if r.status == "locked" else r.wall_s),
        )
    out.print(table)


def _executor_options(
    executor: str,
    workers: str,
    threads: int | None,
    address: str | None,
    cpus: float,
    gpus: float,
    wait: bool,
    device: str,
    todo: list[RunSpec],
) -> Any:
    from practicecli import executors

    if executor not in executors.EXECUTORS:
        raise UsageError(
            f"--executor {executor}: unknown (valid: {', '.join(executors.EXECUTORS)})"
        )
    n = executors.parse_workers(workers, device, todo)
    if executor == "ray" and workers not in ("1", "auto"):
        raise UsageError(f"--workers {workers}: local only (Ray places runs by --cpus-per-run)")
    if executor == "local" and address is not None:
        raise UsageError(f"--address {address}: only with --executor ray")
    if threads is not None and threads < 1:
        raise UsageError(f"--threads-per-run {threads}: must be 1 or more")
    if cpus <= 0 or gpus < 0:
        bad = f"--cpus-per-run {cpus:g}" if cpus <= 0 else f"--gpus-per-run {gpus:g}"
        raise UsageError(f"{bad}: must be positive (GPUs may be 0 or a fraction)")
    return executors.Options(executor, n, threads, address, cpus, gpus, wait)


def _check_layouts(plan: list[tuple[RunSpec, int]]) -> None:
    from practicecli.envs import registry

    for spec in {s.config_hash: s for s, _ in plan}.values():
        e = spec.env
        if registry.info(e.id).is_grid and (e.map_file is not None or e.layout_seed is not None):
            registry.layout_of(spec)


def _run_state(results: store.Store, spec: RunSpec, seed: int) -> str:
    """new, done or resume (anything else with a manifest)."""
    m = results.read_manifest(results.run_dir(spec, seed)) if results.runs.is_dir() else None
    return "new" if m is None else ("done" if m.get("status") == "done" else "resume")


def _is_done(results: store.Store, spec: RunSpec, seed: int) -> bool:
    return _run_state(results, spec, seed) == "done"


def _plan_line(
    plan: list[tuple[RunSpec, int]], results: store.Store, workers: int, profile: str
) -> str:
    """The first line of `practice run`: how much it is about to do."""
    states = [_run_state(results, spec, seed) for spec, seed in plan]
    ests = [
        estimate_seconds(spec) or 0.0
        for (spec, _), st in zip(plan, states, strict=True)
        if st != "done"
    ]
    todo = len(ests)
    wall = sum(ests) / (workers * worker_efficiency()) if workers > 1 else sum(ests)
    resume = sum(st == "resume" for st in states)
    return (
        f"{len(plan)} runs at profile {profile}: {todo} to do ({resume} from a checkpoint), "
        f"{len(plan) - todo} done; estimated {_fmt_duration(wall)} with {workers} at once "
        "(`--dry-run` shows the plan)"
    )


def _print_plan(plan: list[tuple[RunSpec, int]], results: store.Store, workers: int) -> None:
    table = Table(title="Plan (dry run)")
    for col in ("run", "seed", "config", "state", "est. time"):
        table.add_column(col)
    total = 0.0
    for spec, seed in plan:
        state = _run_state(results, spec, seed).replace("done", "skip (done)")
        est = estimate_seconds(spec) if state != "skip (done)" else 0.0
        total += est or 0.0
        table.add_row(
            f"{spec.env.id}/{spec.method}", str(seed), spec.config_hash, state, _fmt_duration(est)
        )
    out.print(table)
    line = (
        f"{len(plan)} runs, estimated {_fmt_duration(total)} one after another at the rates "
        f"measured on {rates_machine()}"
    )
    if workers > 1:
        wall = total / (workers * worker_efficiency())
        line += f"; {workers} at once (--workers): about {_fmt_duration(wall)}"
    out.print(line)


# -- plot / compare / aggregate / report ----------------------------------------------------------


@app.command()
@_handle
def plot(
    targets: Annotated[list[str], typer.Argument(metavar="TARGET", help="Figure ids, or all.")],
    results_dir: ResultsDir = Path("results"),
    figures_dir: Annotated[Path, typer.Option("--figures-dir", help="Where to write.")] = Path(
        "figures"
    ),
    profile: Annotated[
        str | None, typer.Option("--profile", help="Use runs of this profile (default: best).")
    ] = None,
    reading: ReadingOpt = None,
    set_: SetOpt = None,
) -> None:
    """Draw figures and tables from the runs in the store (PNG and PDF), under one
    reading (files of a reading other than the default are named fig-READING)."""
    if profile is not None:
        _profile(profile)
    overrides = parse_overrides(set_ or [])
    figs = experiments.expand_targets(targets)
    results = store.Store(results_dir)
    results.check_schema()
    failed = []
    for fig in figs:
        try:
            drawn = figures.draw(
                fig, results, figures_dir, profile, overrides, reading=_reading(reading)
            )
        except PracticeError as exc:
            failed.append(fig.id)
            err.print(f"error: {exc}", markup=False, soft_wrap=True)
            continue
        files = ", ".join(str(p) for p in drawn.files)
        prof = f" (profile {drawn.profile})" if drawn.profile else ""
        out.print(f"{fig.id}{prof}: {files}", markup=False)
    if failed:
        if len(figs) > 1:
            err.print(
                f"{len(failed)} of {len(figs)} could not be drawn: {', '.join(failed)}",
                markup=False,
            )
        raise typer.Exit(1)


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


def _num(v: float) -> float | str:
    return "inf" if v == float("inf") else v


def _fmt_time(t: Any) -> str:
    def f(v: float) -> str:
        return "not reached" if v == float("inf") else f"{v:.0f}"

    return f"{f(t.median)} [{f(t.low)}, {f(t.high)}] ({t.reached:.0%} reached)"


def _find_compare_runs(
    results: store.Store,
    methods: list[str],
    env: str | None,
    profile: str | None,
    overrides: dict[str, str],
    reading_list: list[readings.Reading],
) -> dict[str, list[list[analysis.MethodRuns]]]:
    """Finished runs per environment: one group of the named methods per reading."""
    from practicecli.config import ENVS

    envs = [env] if env else list(ENVS)
    found: dict[str, list[list[analysis.MethodRuns]]] = {}
    missing = []
    for e in envs:
        fig = experiments.Figure(
            "compare", "compare", "reward", (experiments.Panel(e, tuple(methods)),)
        )
        groups = []
        for r in reading_list:
            fr = analysis.load_figure_runs(results, fig, profile, overrides, reading=r)
            if fr.runs and not fr.missing:
                groups.append([fr.runs[(e, m)] for m in methods])
            elif env:
                missing += [f"{a}/{b} ({r.name})" for a, b in fr.missing]
        if len(groups) == len(reading_list):
            found[e] = groups
    if not found:
        which = (
            ", ".join(missing) if missing else ", ".join(f"{e}/{m}" for e in envs for m in methods)
        )
        have = sorted(
            {(m.get("env"), m.get("profile")) for m in results.manifests()} - {(None, None)}
        )
        held = "; the store holds " + ", ".join(f"{e} ({p})" for e, p in have) if have else ""
        names = " ".join(f"--reading {r.name}" for r in reading_list)
        raise PracticeError(
            f"no finished runs for {which} in {results.root} ({names}){held}; make them "
            f"with `practice run fig5.10 --seeds 5 --profile quick` (or fig5.5 for maze8 "
            "base/one-step)"
        )
    return found


@app.command()
@_handle
def compare(
    methods: Annotated[
        list[str], typer.Argument(metavar="METHOD", help=f"Methods: {', '.join(METHODS)}.")
    ],
    env: Annotated[
        str | None, typer.Option("--env", help="An environment (default: every one with runs).")
    ] = None,
    results_dir: ResultsDir = Path("results"),
    profile: Annotated[
        str | None, typer.Option("--profile", help="Use runs of this profile (default: best).")
    ] = None,
    fmt: Annotated[str, typer.Option("--format", help="table, json, csv or markdown.")] = "table",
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
    for m in methods:
        if m not in METHODS:
            raise UsageError(f"unknown method {m!r} (valid: {', '.join(METHODS)})")
    if fmt not in ("table", "json", "csv", "markdown"):
        raise UsageError(f"--format {fmt}: unknown (valid: table, json, csv, markdown)")
    from practicecli.config import ENVS

    if env is not None and env not in ENVS:
        raise UsageError(f"--env {env}: unknown environment (valid: {', '.join(ENVS)})")
    if profile is not None:
        _profile(profile)
    reading_list = [_reading(r) for r in dict.fromkeys(reading or [None])]  # type: ignore[list-item]
    results = store.Store(results_dir)
    found = _find_compare_runs(
        results, methods, env, profile, parse_overrides(set_ or []), reading_list
    )
    metrics_by_env = {
        e: [
            m
            for runs in groups
            for m in analysis.compare_methods(runs, threshold=experiments.THRESHOLDS[e])
        ]
        for e, groups in found.items()
    }
    all_rows = [row for ms in metrics_by_env.values() for row in _metrics_rows(ms)]
    if fmt == "json":
        out.print_json(json.dumps(all_rows))
        return
    if fmt == "csv":
        import pandas as pd

        sys.stdout.write(pd.DataFrame(all_rows).to_csv(index=False))
        return
    for e, groups in found.items():
        metrics = metrics_by_env[e]
        prof = groups[0][0].spec.profile
        thr = experiments.THRESHOLDS[e]
        window = "10-episode" if e in ("maze8", "maze16") else "100-episode"
        has_eval = any(m.eval_time_to_threshold is not None for m in metrics)
        headers = [
            "method",
            "reading",
            "seeds",
            f"{metrics[0].time_unit} to {thr:g} (median [95% CI])",
            *(["greedy eval to threshold"] if has_eval else []),
            "final return [95% CI]",
            "AUC",
            "IQM final",
            f"P(> {methods[0]})",
            "interactions",
        ]
        body = [
            [
                m.method,
                m.reading,
                str(m.seeds),
                _fmt_time(m.time_to_threshold),
                *(
                    [_fmt_time(m.eval_time_to_threshold) if m.eval_time_to_threshold else "-"]
                    if has_eval
                    else []
                ),
                f"{m.final_mean:.1f} [{m.final_low:.1f}, {m.final_high:.1f}]",
                f"{m.auc:.1f}",
                f"{m.iqm_final:.1f}",
                f"{m.poi:.2f} [{m.poi_low:.2f}, {m.poi_high:.2f}]",
                f"{m.env_interactions:.0f}",
            ]
            for m in metrics
        ]
        title = f"{e} (profile {prof}; threshold {thr:g} on the {window} moving average)"
        if fmt == "markdown":
            sys.stdout.write(f"**{title}**\n\n" + markdown_table(headers, body) + "\n")
        else:
            table = Table(title=title)
            for h in headers:
                table.add_column(h)
            for row in body:
                table.add_row(*row)
            out.print(table)


def markdown_table(headers: list[str], rows: list[list[str]]) -> str:
    """A GitHub markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + " --- |" * len(headers)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


@app.command("export")
@_handle
def export_runs(
    what: Annotated[
        str,
        typer.Argument(
            metavar="[WHAT]", help="store (default): bank the runs; tensorboard: their scalars."
        ),
    ] = "store",
    to: Annotated[Path, typer.Option("--to", help="The directory to write into.")] = Path(),
    results_dir: ResultsDir = Path("results"),
    snapshots: Annotated[
        str, typer.Option("--snapshots", help="conv (conv layers only), all or none.")
    ] = "conv",
) -> None:
    """Copy every finished run, without checkpoints, into another store (banked
    evidence): rows, step logs, manifests, snapshots. A run already there with the same
    rows is skipped; one with different rows is refused (exit 1) and nothing is written.
    `practice export tensorboard --to DIR` writes every run's scalars for TensorBoard."""
    from practicecli import bank

    if what not in ("store", "tensorboard"):
        raise UsageError(f"export {what}: unknown (valid: store, tensorboard)")
    if to == Path():
        raise UsageError("export: --to DIR is required (the directory to write into)")
    src = _existing_store(results_dir, "--results-dir")
    if what == "tensorboard":
        from practicecli import tblog

        for name, happened in tblog.export(src, to):
            out.print(f"{name}: {happened}", markup=False)
        out.print(f"wrote TensorBoard scalars to {to} (tensorboard --logdir {to})", markup=False)
        return
    if to.resolve() == src.root.resolve():
        raise UsageError(f"--to {to}: is the --results-dir itself; choose another directory")
    _print_copy(bank.copy_runs([src], store.Store(to), snapshots), f"exported to {to}")  # type: ignore[arg-type]


@app.command("import")
@_handle
def import_runs(
    sources: Annotated[
        list[Path], typer.Argument(metavar="STORE", help="Stores to import (exported or not).")
    ],
    results_dir: ResultsDir = Path("results"),
) -> None:
    """Add the finished runs of other stores to this one. A run already here with the
    same rows is skipped; one with different rows is refused (exit 1, naming both) and
    nothing is written."""
    from practicecli import bank

    srcs = [_existing_store(p, "import") for p in sources]
    dest = store.Store(results_dir)
    for s in srcs:
        if s.root.resolve() == dest.root.resolve():
            raise UsageError(f"import {s.root}: is the --results-dir itself")
    _print_copy(bank.copy_runs(srcs, dest), f"imported into {results_dir}")


def _existing_store(path: Path, flag: str) -> store.Store:
    if not (path / "runs").is_dir():
        raise UsageError(f"{flag} {path}: not a results store (no runs/ directory)")
    return store.Store(path)


def _print_copy(report: Any, what: str) -> None:
    out.print(
        f"{what}: {len(report.copied)} runs copied, {len(report.identical)} already there "
        f"with identical rows",
        markup=False,
        soft_wrap=True,
    )
    if report.unfinished:
        names = ", ".join(report.unfinished)
        out.print(f"not copied (unfinished): {names}", markup=False, soft_wrap=True)


@app.command()
@_handle
def status(results_dir: ResultsDir = Path("results")) -> None:
    """Every run in the store: done, running (with its lock holder), interrupted, failed."""
    results = store.Store(results_dir)
    if results.root.exists() and not results.root.is_dir():
        raise UsageError(f"--results-dir {results_dir}: is a file, not a directory")
    results.check_schema()
    states = results.run_states()
    if not states:
        out.print(f"no runs in {results_dir} (`practice run TARGET` makes them)")
        return
    table = Table(title=f"Runs in {results_dir}")
    for col in ("run", "state", "episodes", "checkpoint", "updated", "detail"):
        table.add_column(col, overflow="fold")
    for r in states:
        table.add_row(
            r["run"],
            r["state"],
            "-" if r["episodes"] is None else str(r["episodes"]),
            r.get("checkpoint", "-"),
            r["updated"] or "-",
            r["detail"],
        )
    out.print(table)
    counts = collections.Counter(r["state"] for r in states)
    out.print(", ".join(f"{n} {k}" for k, n in counts.items()))


@app.command()
@_handle
def aggregate(
    targets: Annotated[
        list[str] | None, typer.Argument(metavar="TARGET", help="Figure ids, or all.")
    ] = None,
    results_dir: ResultsDir = Path("results"),
    profile: Annotated[str | None, typer.Option("--profile")] = None,
    reading: ReadingOpt = None,
) -> None:
    """Write <results-dir>/aggregate/<figure>.parquet: mean and 95% band over seeds."""
    from practicecli import aggregate as agg

    figs = experiments.expand_targets(targets or ["all"])
    results = store.Store(results_dir)
    results.check_schema()
    written, failed = agg.aggregate_figures(results, figs, profile, err, _reading(reading))
    for path in written:
        out.print(str(path), markup=False)
    if failed and not written:
        raise typer.Exit(1)


@app.command()
@_handle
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
    profile: Annotated[str | None, typer.Option("--profile")] = None,
    reading: ReadingOpt = None,
) -> None:
    """A markdown report: each claim of the thesis with our numbers and a verdict."""
    from practicecli import report as rep

    if profile is not None:
        _profile(profile)
    results = store.Store(results_dir)
    results.check_schema()
    if html is not None:
        from practicecli import bench, html_report

        page = html_report.render(results, profile, _reading(reading), bench.machine())
        store.write_text(html, page)
        out.print(f"wrote {html}", markup=False)
        if output is None:
            return
    text = rep.build_report(results, profile, _reading(reading))
    if output is None:
        sys.stdout.write(text)
    else:
        store.write_text(output, text)
        out.print(f"wrote {output}", markup=False)


# -- bench -----------------------------------------------------------------------------

bench_app = typer.Typer(
    help="Benchmarks that print figures (rich table or --json).", no_args_is_help=True
)
app.add_typer(bench_app, name="bench")

JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]
SaveRatesOpt = Annotated[
    Path | None,
    typer.Option(
        "--save-rates",
        help="Also record the measured rate (with this machine and date) in a rates file; "
        "point PRACTICE_RATES at it for the cost estimates.",
    ),
]


def _print_bench(rows: list[dict[str, Any]], as_json: bool, title: str) -> None:
    if as_json:
        sys.stdout.write(json.dumps(rows[0] if len(rows) == 1 else rows) + "\n")
        return
    for row in rows:
        table = Table(title=title)
        table.add_column("figure")
        table.add_column("value")
        for k, v in row.items():
            if isinstance(v, dict):
                v = ", ".join(f"{a}={b}" for a, b in v.items())
            table.add_row(k, f"{v:,}" if isinstance(v, int) and not isinstance(v, bool) else str(v))
        out.print(table)


@bench_app.command("replay")
@_handle
def bench_replay(
    env: Annotated[str, typer.Option("--env", help="An environment id.")] = "breakout",
    capacity: Annotated[int, typer.Option("--capacity", help="Transitions to fill.")] = 20_000,
    as_json: JsonOpt = False,
) -> None:
    """Fill a replay with real transitions (random actions): bytes per transition, rates."""
    from practicecli import bench

    _check_env(env)
    if capacity < 1:
        raise UsageError(f"--capacity {capacity}: must be >= 1")
    _print_bench([bench.bench_replay(env, capacity)], as_json, f"replay, {env}")


@bench_app.command("practice")
@_handle
def bench_practice(
    env: Annotated[
        list[str] | None, typer.Option("--env", help="Environments (default: all five).")
    ] = None,
    device: DeviceOpt = "auto",
    precision: PrecisionOpt = "fp32",
    steps: Annotated[int, typer.Option("--steps", help="Timed updates per round.")] = 5,
    rounds: Annotated[int, typer.Option("--rounds", help="Alternating rounds.")] = 3,
    as_json: JsonOpt = False,
    save_rates: SaveRatesOpt = None,
) -> None:
    """Practice updates per second: plain (full head, default Adam), full head + fused
    Adam, and the taken-action slice + fused Adam; the slice's loss/gradient difference."""
    from practicecli import bench
    from practicecli.config import ENVS
    from practicecli.engine import resolve_device

    envs = env or list(ENVS)
    for e in envs:
        _check_env(e)
    _check_precision(precision)
    _check_counts(("--steps", steps), ("--rounds", rounds))
    rows = bench.bench_practice(envs, resolve_device(device), precision, steps, rounds)
    _print_bench(rows, as_json, "practice update")
    if save_rates is not None:
        for r in rows:
            costs.save_rate(save_rates, "seconds_per_practice_step", r["env"],
                            1.0 / r["taken_updates_per_s"], r.get("machine", bench.machine()),
                            f"practice bench practice --env {r['env']} ({precision})")  # fmt: skip
        err.print(f"rates saved to {save_rates}", markup=False)


@bench_app.command("throughput")
@_handle
def bench_throughput(
    env: Annotated[str, typer.Option("--env", help="An environment id.")] = "breakout",
    steps: Annotated[
        int | None,
        typer.Option("--steps", help="RL env steps (default: 20,000 Atari, 3,000 maze)."),
    ] = None,
    device: DeviceOpt = "auto",
    precision: PrecisionOpt = "fp32",
    compile_: CompileOpt = "auto",
    as_json: JsonOpt = False,
    save_rates: SaveRatesOpt = None,
) -> None:
    """Env steps per second of real base-DQN training at the paper settings (Atari:
    Table 5.2, replay 100,000; maze: Table 5.1), after learning starts."""
    from practicecli import bench
    from practicecli.config import ATARI_ENVS, resolve
    from practicecli.engine import resolve_device

    _check_env(env)
    _check_precision(precision)
    _check_compile(compile_)
    if steps is None:
        steps = 20_000 if env in ATARI_ENVS else 3_000
    starts = resolve(env, "base", "paper").dqn.learning_starts
    if steps <= starts:
        raise UsageError(f"--steps {steps}: must exceed learning_starts={starts} for {env}")
    row = bench.bench_throughput(env, steps, resolve_device(device), precision, compile_)
    _print_bench([row], as_json, f"training throughput, {env}")
    if save_rates is not None:
        source = f"practice bench throughput --env {env} --steps {steps} ({precision})"
        rate = 1.0 / row["sps_after_learning_starts"]
        costs.save_rate(save_rates, "seconds_per_env_step", env, rate, row["machine"], source)
        err.print(f"rates saved to {save_rates}", markup=False)


@bench_app.command("update")
@_handle
def bench_update(
    env: Annotated[str, typer.Option("--env", help="An environment id.")] = "breakout",
    device: DeviceOpt = "auto",
    precision: PrecisionOpt = "fp32",
    compile_: CompileOpt = "auto",
    updates: Annotated[int, typer.Option("--updates", help="Timed updates per round.")] = 30,
    rounds: Annotated[int, typer.Option("--rounds", help="Alternating rounds.")] = 3,
    as_json: JsonOpt = False,
) -> None:
    """DQN updates per second: the engine's update beside a bare PyTorch loop."""
    from practicecli import bench
    from practicecli.engine import resolve_device

    _check_env(env)
    _check_precision(precision)
    _check_compile(compile_)
    _check_counts(("--updates", updates), ("--rounds", rounds))
    row = bench.bench_update(env, resolve_device(device), precision, compile_, updates, rounds)
    _print_bench([row], as_json, f"DQN update, {env}")


@bench_app.command("memory")
@_handle
def bench_memory(
    seeds: Annotated[int, typer.Option("--seeds", help="Seeds of the whole plan.")] = 2,
    as_json: JsonOpt = False,
) -> None:
    """Peak resident memory of the largest single smoke run and of `practice run all
    --seeds N --profile smoke` in one process (memory must not grow across runs)."""
    from practicecli.bench_memory import bench_memory as measure

    _check_counts(("--seeds", seeds))
    _print_bench([measure(seeds)], as_json, "peak resident memory")


def _check_env(env: str) -> None:
    from practicecli.config import ENVS

    if env not in ENVS:
        raise UsageError(f"--env {env}: unknown environment (valid: {', '.join(ENVS)})")


def _check_counts(*options: tuple[str, int]) -> None:
    for name, value in options:
        if value < 1:
            raise UsageError(f"{name} {value}: must be >= 1")


def _check_precision(precision: str) -> None:
    if precision not in PRECISIONS:
        raise UsageError(f"--precision {precision}: unknown (valid: {', '.join(PRECISIONS)})")


def _check_compile(mode: str) -> None:
    if mode not in COMPILE_MODES:
        raise UsageError(f"--compile {mode}: unknown (valid: {', '.join(COMPILE_MODES)})")


try:  # Typer >= 0.26 vendors click; older versions depend on it.
    from typer._click.exceptions import UsageError as ClickUsageError
except ImportError:  # pragma: no cover
    from click.exceptions import UsageError as ClickUsageError  # type: ignore[no-redef,assignment]


def main() -> None:
    """Console entry point: Typer's own usage errors also become one line, exit 2."""
    try:
        rc = app(standalone_mode=False, prog_name="practice")
    except ClickUsageError as exc:
        message = exc.format_message()
        if type(exc).__name__ == "NoArgsIsHelpError":  # `practice` alone: show the help
            out.print(message or (exc.ctx.get_help() if exc.ctx else ""), markup=False)
            sys.exit(0)
        hint = f" (see `{exc.ctx.command_path} --help`)" if exc.ctx else ""
        err.print(f"error: {message}{hint}", markup=False, soft_wrap=True)
        sys.exit(2)
    except BrokenPipeError:  # `practice show fig5.5 | head`: the reader has what it wanted
        import os

        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(0)
    except typer.Abort:
        err.print("interrupted; rerun the same command to continue", markup=False)
        sys.exit(130)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    sys.exit(rc if isinstance(rc, int) else 0)
