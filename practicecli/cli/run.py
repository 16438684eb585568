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
from practicecli.cli.plan import CONFIRM_OVER_H_DEFAULT, Plan
from practicecli.errors import UsageError
from practicecli.results import store
from practicecli.run import costs, interrupts
from practicecli.run.progress import PlainReporter, RichReporter
from practicecli.run.workers import EXECUTORS, Options, label_of, parse_workers
from practicecli.specs.config import RunSpec, flatten, format_value
from practicecli.specs.overrides import parse_overrides
from practicecli.specs.profiles import resolve
from practicecli.thesis import experiments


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
            ests = [costs.estimate_seconds(s) for s in fig.specs(profile)]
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
    with_sources: Annotated[
        bool,
        typer.Option(
            "--sources",
            help="After each value, which step set it: paper (the thesis), reading NAME, "
            "profile NAME, variant NAME or --set.",
        ),
    ] = False,
) -> None:
    """Print the resolved spec of every run of TARGET, one `key = value` per line."""
    from practicecli.specs.profiles import sources

    fig = experiments.get_figure(target)
    prof, overrides, r = check_profile(profile), parse_overrides(set_ or []), reading_of(reading)
    if not fig.run_keys():
        out.print(f"# {fig.id}: needs no runs", markup=False)
    for env_id, method in fig.run_keys():
        spec = resolve(env_id, method, prof, overrides, r)
        out.print(
            f"# {fig.id} {spec.env.id}/{spec.arm} config_hash={spec.config_hash}",
            markup=False,
        )
        where = sources(env_id, method, prof, overrides, r) if with_sources else {}
        for key, value in flatten(spec).items():
            line = f"{key} = {format_value(value)}"
            if with_sources:
                line = f"{line:<48}  # {where[key]}"
            out.print(line, markup=False, highlight=False)
        out.print("")


@app.command(short_help="Train what targets need; resumes, skips what is done.")
@handle
def run(
    targets: Annotated[list[str], typer.Argument(metavar="TARGET", help="Figure ids, or all.")],
    seeds: Annotated[
        str, typer.Option("--seeds", metavar="N", help="Run seeds 0..N-1 (or A-B, or A,B,C).")
    ] = "1",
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
) -> None:
    """Train every run that TARGETS need; finished runs are skipped, unfinished ones resumed.

    Ctrl-C or SIGTERM checkpoints and exits (130 / 143); rerun the same command to resume.
    """

    from practicecli.run import executors
    from practicecli.run.devices import resolve_device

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
    planned = Plan(plan, results)  # each manifest read once
    todo = planned.todo()
    opts = _executor_options(
        executor, workers, threads_per_run, address, cpus, gpus, wait, device, todo
    )
    if tensorboard is not None:
        from practicecli.results import tblog

        tblog.writer_class()  # a one-line usage error if the extra is missing
        if tensorboard.exists() and not tensorboard.is_dir():
            raise UsageError(f"--tensorboard {tensorboard}: is a file, not a directory")
        opts = dataclasses.replace(opts, tensorboard=str(tensorboard))
    n_workers = opts.workers if opts.executor == "local" else 1
    if opts.executor == "local":
        from practicecli.run.costs import bf16_warning

        for prec in sorted({spec.precision for spec, _ in plan}):
            warning = bf16_warning(resolve_device(device), prec)
            if warning:
                err.print(warning, markup=False, highlight=False, soft_wrap=True)
    figs = experiments.figures_of(targets, profile, overrides, reading_of(reading))
    if dry_run:
        planned.print(n_workers, figs)
        return
    if not yes:
        planned.confirm(n_workers, profile, figs, reading_of(reading),
                           (targets, overrides, seed_list, method, env))  # fmt: skip
    # On Ray the workers resolve `auto` themselves (the driver may have no GPU).
    dev = resolve_device(device) if opts.executor == "local" else None
    if opts.address is not None:
        from practicecli.run import ray_executor

        ray_executor.check_address(opts.address)  # before the progress bars
    results.ensure_writable()
    err.print(planned.line(n_workers, profile), markup=False, soft_wrap=True)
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
        labels = [label_of(spec, seed) for spec, seed in plan]
        reporters: dict[str, Any] = {
            label: PlainReporter(err, label) if plain else RichReporter(bars, overall, label)
            for label in labels
        }

        def done(spec: RunSpec, seed: int, result: Any, spent: float) -> None:
            reporter = reporters[label_of(spec, seed)]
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

    if executor not in EXECUTORS:
        raise UsageError(f"--executor {executor}: unknown (valid: {', '.join(EXECUTORS)})")
    n = parse_workers(workers, device, todo)
    if executor == "ray" and workers not in ("1", "auto"):
        raise UsageError(f"--workers {workers}: local only (Ray places runs by --cpus-per-run)")
    if executor == "local" and address is not None:
        raise UsageError(f"--address {address}: only with --executor ray")
    if threads is not None and threads < 1:
        raise UsageError(f"--threads-per-run {threads}: must be 1 or more")
    if cpus <= 0 or gpus < 0:
        bad = f"--cpus-per-run {cpus:g}" if cpus <= 0 else f"--gpus-per-run {gpus:g}"
        raise UsageError(f"{bad}: must be positive (GPUs may be 0 or a fraction)")
    return Options(executor, n, threads, address, cpus, gpus, wait)


def _check_layouts(plan: list[tuple[RunSpec, int]]) -> None:
    from practicecli.envs import registry

    for spec in {s.config_hash: s for s, _ in plan}.values():
        e = spec.env
        if registry.info(e.id).is_grid and (e.map_file is not None or e.layout_seed is not None):
            registry.layout_of(spec)
