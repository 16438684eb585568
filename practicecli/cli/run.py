"""`practice list`, `show` and `run`: what a target needs and training it. Each
command parses its options, calls experiments / executors, and renders the answer."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from practicecli import costs, experiments, interrupts, store
from practicecli.cli.common import (
    CompileOpt,
    DeviceOpt,
    FormatOpt,
    PlainTable,
    PrecisionOpt,
    Profile,
    ReadingOpt,
    ResultsDir,
    SetOpt,
    app,
    check_compile,
    check_format,
    check_precision,
    check_profile,
    emit_table,
    err,
    fmt_duration,
    handle,
    out,
    parse_seeds,
    reading_of,
)
from practicecli.config import RunSpec, flatten, format_value
from practicecli.costs import worker_efficiency
from practicecli.errors import UsageError
from practicecli.methods import build_schedule, size
from practicecli.overrides import parse_overrides
from practicecli.progress import PlainReporter, RichReporter

# On a terminal, `practice run` asks before a plan estimated over this many hours
# (PRACTICE_CONFIRM_OVER_H sets another; off a terminal it never asks).
CONFIRM_OVER_H_DEFAULT = 12.0
CONFIRM_ENV = "PRACTICE_CONFIRM_OVER_H"


def _runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


def estimate_seconds(spec: RunSpec) -> float | None:
    return costs.estimate_seconds(spec)


@app.command("list", short_help="Every figure and table id, its runs and cost per seed.")
@handle
def list_figures(profile: Profile = "paper", fmt: FormatOpt = "table") -> None:
    """Every figure and table id with its runs and an estimated cost per seed."""
    profile = check_profile(profile)
    check_format(fmt)
    records, rows = [], []
    for fig in experiments.FIGURES.values():
        keys = fig.run_keys() if experiments.needs_runs(fig) else []
        cost: float | None = 0.0
        if experiments.needs_runs(fig) and fig.kind == "reward":
            ests = [estimate_seconds(s) for s in fig.specs(profile)]
            cost = None if any(e is None for e in ests) else sum(e for e in ests if e is not None)
        elif experiments.needs_runs(fig):
            cost = None
        records.append({"id": fig.id, "what": fig.title, "runs": [f"{e}/{m}" for e, m in keys],
                        "est_seconds_per_seed": cost})  # fmt: skip
        rows.append((fig, keys, cost))
    body = [
        [fig.id, fig.title, ", ".join(f"{e}/{m}" for e, m in keys) or "none", fmt_duration(c)]
        for fig, keys, c in rows
    ]
    title = f"Figures and tables (cost per seed, profile {profile}, {costs.rates_words()})"
    emit_table(title, ["id", "what", "runs", "est. cost / seed"], body, fmt, records=records)


@app.command(short_help="Print the resolved spec of every run of a target.")
@handle
def show(
    target: Annotated[str, typer.Argument(metavar="TARGET", help="A figure id, e.g. fig5.5.")],
    profile: Profile = "paper",
    reading: ReadingOpt = None,
    set_: SetOpt = None,
) -> None:
    """Print the resolved spec of every run of TARGET, one `key = value` per line."""
    fig = experiments.get_figure(target)
    specs = fig.specs(check_profile(profile), parse_overrides(set_ or []), reading_of(reading))
    if not specs:
        out.print(f"# {fig.id}: needs no runs", markup=False)
    for spec in specs:
        out.print(
            f"# {fig.id} {spec.env.id}/{spec.arm} config_hash={spec.config_hash}",
            markup=False,
        )
        for key, value in flatten(spec).items():
            out.print(f"{key} = {format_value(value)}", markup=False, highlight=False)
        out.print("")


@app.command(short_help="Train what targets need; resumes, skips what is done.")
@handle
def run(
    targets: Annotated[list[str], typer.Argument(metavar="TARGET", help="Figure ids, or all.")],
    seeds: Annotated[str, typer.Option("--seeds", metavar="N", help="Run seeds 0..N-1.")] = "1",
    profile: Profile = "paper",
    results_dir: ResultsDir = Path("results"),
    device: DeviceOpt = "auto",
    precision: PrecisionOpt = "fp32",
    compile_: CompileOpt = "auto",
    reading: ReadingOpt = None,
    set_: SetOpt = None,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="Print the plan only.")] = False,
    method: Annotated[
        list[str] | None,
        typer.Option(
            "--method",
            metavar="M",
            help="Only this method or variant; repeat for more (--method base --method one-step).",
        ),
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
    yes: Annotated[
        bool,
        typer.Option(
            "--yes",
            "-y",
            help="Start without asking, however long the estimate (on a terminal a plan "
            f"over {CONFIRM_OVER_H_DEFAULT:g} h by the estimate asks first; off a terminal "
            "it never asks).",
        ),
    ] = False,
    trust_checkpoint: Annotated[
        bool,
        typer.Option(
            "--trust-checkpoint",
            help="Resume from checkpoints of an older version, which need unpickling: "
            "only for checkpoints you wrote yourself (docs/security.md).",
        ),
    ] = False,
) -> None:
    """Train every run that TARGETS need; finished runs are skipped, unfinished ones resumed.

    Ctrl-C or SIGTERM checkpoints and exits (130 / 143); rerun the same command to resume.
    """
    import os

    from practicecli import checkpoints, executors
    from practicecli.devices import resolve_device

    if trust_checkpoint:  # in the environment, so worker processes see it too
        os.environ[checkpoints.TRUST_ENV] = "1"

    profile = check_profile(profile)
    seed_list = parse_seeds(seeds)
    check_precision(precision)
    check_compile(compile_)
    if device not in ("auto", "cpu", "cuda"):
        raise UsageError(f"--device {device}: unknown (valid: auto, cpu, cuda)")
    overrides = parse_overrides(set_ or [])
    if precision != "fp32":
        overrides = {"precision": precision, **overrides}
    if compile_ != "auto":
        overrides = {"compile": compile_, **overrides}
    plan = experiments.plan_runs(
        targets, profile, overrides, seed_list, method, env, reading_of(reading)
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
    n_workers = opts.workers if opts.executor == "local" else 1
    if opts.executor == "local":
        from practicecli.costs import bf16_warning

        for prec in sorted({spec.precision for spec, _ in plan}):
            warning = bf16_warning(resolve_device(device), prec)
            if warning:
                err.print(warning, markup=False, highlight=False, soft_wrap=True)
    figs = experiments.figures_of(targets, profile, overrides, reading_of(reading))
    if dry_run:
        _print_plan(plan, results, n_workers, figs)
        return
    if not yes:
        _confirm_long_plan(plan, results, n_workers, profile, figs, reading_of(reading),
                           (targets, overrides, seed_list, method, env))  # fmt: skip
    # On Ray the workers resolve `auto` themselves (the driver may have no GPU).
    dev = resolve_device(device) if opts.executor == "local" else None
    if opts.address is not None:
        from practicecli import ray_executor

        ray_executor.check_address(opts.address)  # before the progress bars
    results.ensure_writable()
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
    table = PlainTable(title=f"Runs in {results_dir} (profile {profile}, {on})")
    table.add_column("run", no_wrap=True)
    for col in ("status", "episodes", "RL steps", "interactions", "return, last 10%", "wall"):
        table.add_column(col)
    for spec, seed, r, spent in summary:
        table.add_row(
            f"{spec.env.id}/{spec.arm} s{seed}",
            r.status,
            str(r.episodes),
            str(r.env_steps),
            str(r.env_interactions),
            "-" if r.final_return is None else f"{r.final_return:.1f}",
            fmt_duration(spent if r.status == "locked" else r.wall_s),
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


def _manifest(results: store.Store, spec: RunSpec, seed: int) -> store.Manifest | None:
    return results.run_dir(spec, seed).manifest() if results.runs.is_dir() else None


def _state(m: store.Manifest | None) -> str:
    """new, done or resume (anything else with a manifest)."""
    return "new" if m is None else ("done" if m.status == "done" else "resume")


def _left_seconds(spec: RunSpec, m: store.Manifest | None) -> float | None:
    """The estimated cost of what is left of a run: nothing if done, all of it if new,
    from its saved position if it resumes."""
    if m is None:
        return estimate_seconds(spec)
    if m.status == "done":
        return 0.0
    c = m.counters
    return costs.estimate_seconds(spec, int(c.get("phase", 0)), int(c.get("phase_progress", 0)))


def _is_done(results: store.Store, spec: RunSpec, seed: int) -> bool:
    return _state(_manifest(results, spec, seed)) == "done"


def _plan_wall(
    plan: list[tuple[RunSpec, int]], results: store.Store, workers: int
) -> tuple[int, int, float]:
    """(runs to do, of them resumed, estimated wall seconds with ``workers`` at once)."""
    ms = [_manifest(results, spec, seed) for spec, seed in plan]
    states = [_state(m) for m in ms]
    ests = [
        _left_seconds(spec, m) or 0.0
        for (spec, _), m, st in zip(plan, ms, states, strict=True)
        if st != "done"
    ]
    wall = sum(ests) / (workers * worker_efficiency()) if workers > 1 else sum(ests)
    return len(ests), sum(st == "resume" for st in states), wall


def confirm_over_s() -> float:
    """The estimate above which `practice run` asks first on a terminal (seconds)."""
    import os

    from practicecli.errors import non_negative_float

    text = os.environ.get(CONFIRM_ENV)
    if text is None:
        return CONFIRM_OVER_H_DEFAULT * 3600
    return non_negative_float(CONFIRM_ENV, text, "a number of hours >= 0, e.g. 12") * 3600


def _confirm_long_plan(
    plan: list[tuple[RunSpec, int]],
    results: store.Store,
    workers: int,
    profile: str,
    figs: dict[str, list[str]],
    reading: Any,
    again: tuple[Any, ...],
) -> None:
    """On a terminal, a plan estimated over the threshold asks before anything is
    written, naming the cheaper profiles and what they would cost; "no" exits 0."""
    import sys

    over = confirm_over_s()  # a bad PRACTICE_CONFIRM_OVER_H is an error on or off a terminal
    if not (sys.stdin.isatty() and err.is_terminal):
        return  # off a terminal the plan line is printed and it starts (README)
    _, _, wall = _plan_wall(plan, results, workers)
    if wall <= over:
        return
    from practicecli.config import PROFILES

    targets, overrides, seeds, methods, envs = again
    cheaper = []
    for p in PROFILES:
        if p == profile:
            continue
        other = experiments.plan_runs(targets, p, overrides, seeds, methods, envs, reading)
        cost = _plan_wall(other, results, workers)[2]
        if cost < wall:
            cheaper.append(f"--profile {p} about {fmt_duration(cost)}")
    named = ", ".join(dict.fromkeys(f for ids in figs.values() for f in ids))
    err.print(_plan_line(plan, results, workers, profile), markup=False, soft_wrap=True)
    alt = f"; cheaper: {', '.join(cheaper)}" if cheaper else ""
    question = (
        f"{named} at profile {profile} is estimated at {fmt_duration(wall)}{alt}. "
        "Start it? (--yes skips this question)"
    )
    if not typer.confirm(question, default=False, err=True):
        err.print("not started; nothing was written", markup=False)
        raise typer.Exit(0)


def _plan_line(
    plan: list[tuple[RunSpec, int]], results: store.Store, workers: int, profile: str
) -> str:
    """The first line of `practice run`: how much it is about to do."""
    todo, resume, wall = _plan_wall(plan, results, workers)
    return (
        f"{_runs(len(plan))} at profile {profile}: {todo} to do ({resume} from a checkpoint), "
        f"{len(plan) - todo} done; estimated {fmt_duration(wall)} with {workers} at once "
        f"{costs.rates_words()} (`--dry-run` shows the plan)"
    )


def _print_plan(
    plan: list[tuple[RunSpec, int]],
    results: store.Store,
    workers: int,
    figs: dict[str, list[str]],
) -> None:
    table = PlainTable(title="Plan (dry run)")
    for col in ("figure", "run", "seed", "config", "state", "est. time"):
        table.add_column(col)
    total = 0.0
    for spec, seed in plan:
        m = _manifest(results, spec, seed)
        state = _state(m).replace("done", "skip (done)")
        if state == "resume" and m is not None:  # where it resumes; est. is what is left
            phase, done = m.counters.get("phase", 0), m.counters.get("phase_progress", 0)
            schedule = build_schedule(spec)
            if phase < len(schedule):
                total_units, unit = size(schedule[phase])
                state += f" (phase {phase + 1}/{len(schedule)}, {done}/{total_units} {unit})"
        est = _left_seconds(spec, m)
        total += est or 0.0
        table.add_row(
            ", ".join(figs.get(spec.config_hash, [])),
            f"{spec.env.id}/{spec.arm}",
            str(seed),
            spec.config_hash,
            state,
            fmt_duration(est),
        )
    out.print(table)
    line = f"{_runs(len(plan))}, estimated {fmt_duration(total)} one after another"
    line += f" {costs.rates_words()}"
    if workers > 1:
        wall = total / (workers * worker_efficiency())
        line += f"; {workers} at once (--workers): about {fmt_duration(wall)}"
    out.print(line)
