"""`practice bench ...`: benchmarks that print figures (a rich table or --json); the
measuring is in practicecli.bench (speed, calibrate, update, memory)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from practicecli.cli.common import (
    CompileOpt,
    DeviceOpt,
    PlainTable,
    PrecisionOpt,
    ResultsDir,
    app,
    check_compile,
    check_counts,
    check_env,
    check_precision,
    err,
    existing_store,
    handle,
    out,
)
from practicecli.errors import PracticeError, UsageError
from practicecli.run import costs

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


def warn_bf16(device: Any, precision: str) -> None:
    from practicecli.run.costs import bf16_warning

    warning = bf16_warning(device, precision)
    if warning:
        err.print(warning, markup=False, highlight=False, soft_wrap=True)


def _print_bench(rows: list[dict[str, Any]], as_json: bool, title: str) -> None:
    if as_json:
        sys.stdout.write(json.dumps(rows[0] if len(rows) == 1 else rows) + "\n")
        return
    for row in rows:
        table = PlainTable(title=title)
        table.add_column("figure")
        table.add_column("value")
        for k, v in row.items():
            if isinstance(v, dict):
                v = ", ".join(f"{a}={b}" for a, b in v.items())
            table.add_row(k, f"{v:,}" if isinstance(v, int) and not isinstance(v, bool) else str(v))
        out.print(table)


@bench_app.command("replay")
@handle
def bench_replay(
    env: Annotated[str, typer.Option("--env", help="An environment id.")] = "breakout",
    capacity: Annotated[int, typer.Option("--capacity", help="Transitions to fill.")] = 20_000,
    as_json: JsonOpt = False,
) -> None:
    """Fill a replay with real transitions (random actions): bytes per transition, rates."""
    from practicecli.bench import speed as bench

    check_env(env)
    if capacity < 1:
        raise UsageError(f"--capacity {capacity}: must be >= 1")
    _print_bench([bench.bench_replay(env, capacity)], as_json, f"replay, {env}")


@bench_app.command("practice")
@handle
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
    from practicecli.bench import speed as bench
    from practicecli.run.devices import resolve_device
    from practicecli.specs.config import ENVS

    envs = env or list(ENVS)
    for e in envs:
        check_env(e)
    check_precision(precision)
    check_counts(("--steps", steps), ("--rounds", rounds))
    dev = resolve_device(device)
    warn_bf16(dev, precision)
    rows = bench.bench_practice(envs, dev, precision, steps, rounds)
    _print_bench(rows, as_json, "practice update")
    if save_rates is not None:
        for r in rows:
            costs.save_rate(save_rates, "seconds_per_practice_step", r["env"],
                            1.0 / r["taken_updates_per_s"], r.get("machine", bench.machine()),
                            f"practice bench practice --env {r['env']} ({precision})")  # fmt: skip
        err.print(f"rates saved to {save_rates}", markup=False)


@bench_app.command("throughput")
@handle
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
    from practicecli.bench import speed as bench
    from practicecli.envs import registry
    from practicecli.run.devices import resolve_device
    from practicecli.specs.profiles import resolve

    check_env(env)
    check_precision(precision)
    check_compile(compile_)
    if steps is None:
        steps = 3_000 if registry.is_grid(env) else 20_000
    starts = resolve(env, "base", "paper").dqn.learning_starts
    if steps <= starts:
        raise UsageError(f"--steps {steps}: must exceed learning_starts={starts} for {env}")
    dev = resolve_device(device)
    warn_bf16(dev, precision)
    row = bench.bench_throughput(env, steps, dev, precision, compile_)
    _print_bench([row], as_json, f"training throughput, {env}")
    if save_rates is not None:
        source = f"practice bench throughput --env {env} --steps {steps} ({precision})"
        rate = 1.0 / row["sps_after_learning_starts"]
        costs.save_rate(save_rates, "seconds_per_env_step", env, rate, row["machine"], source)
        err.print(f"rates saved to {save_rates}", markup=False)


@bench_app.command("episodes")
@handle
def bench_episodes(
    results_dir: ResultsDir = Path("results"),
    as_json: JsonOpt = False,
    save_rates: SaveRatesOpt = None,
) -> None:
    """Mean RL env steps per training episode of the finished runs of a store, per
    environment, episode cap and reading: what the cost estimates of episode budgets
    multiply by (a reading changes it: a per-step ε runs an untrained agent's episodes
    to the cap)."""
    results = existing_store(results_dir, "--results-dir")
    rows = costs.episode_lengths(results)
    if not rows:
        raise UsageError(f"--results-dir {results_dir}: no finished runs with episode budgets")
    if as_json:
        sys.stdout.write(json.dumps(rows) + "\n")
    else:
        table = PlainTable(title=f"RL env steps per training episode, {results_dir}")
        for col in rows[0]:
            table.add_column(col.replace("_", " "), justify="right")
        for r in rows:
            table.add_row(*(f"{v:,}" if isinstance(v, int) else str(v) for v in r.values()))
        out.print(table)
    if save_rates is not None:
        costs.save_episode_lengths(save_rates, rows, str(results_dir))
        err.print(f"rates saved to {save_rates}", markup=False)


@bench_app.command("update")
@handle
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
    from practicecli.run.devices import resolve_device

    check_env(env)
    check_precision(precision)
    check_compile(compile_)
    check_counts(("--updates", updates), ("--rounds", rounds))
    from practicecli.bench import update as bench_update

    dev = resolve_device(device)
    warn_bf16(dev, precision)
    row = bench_update.bench_update(env, dev, precision, compile_, updates, rounds)
    _print_bench([row], as_json, f"DQN update, {env}")


@bench_app.command("memory")
@handle
def bench_memory(
    seeds: Annotated[int, typer.Option("--seeds", help="Seeds of the whole plan.")] = 2,
    as_json: JsonOpt = False,
) -> None:
    """Peak resident memory of the largest single smoke run and of `practice run all
    --seeds N --profile smoke` in one process (memory must not grow across runs)."""
    from practicecli.bench.memory import bench_memory as measure

    check_counts(("--seeds", seeds))
    _print_bench([measure(seeds)], as_json, "peak resident memory")


@bench_app.command("calibrate", short_help="Measure this machine's rates for the estimates.")
@handle
def bench_calibrate(
    results_dir: Annotated[
        Path | None,
        typer.Option(
            "--results-dir",
            help="Also learn from this store's finished runs made on this CPU (default: "
            "results, if it holds any).",
        ),
    ] = None,
    atari: Annotated[
        bool, typer.Option("--atari/--no-atari", help="Measure Atari too (about a minute more).")
    ] = True,
    env: Annotated[
        list[str] | None, typer.Option("--env", help="Only these environments (repeatable).")
    ] = None,
    measure: Annotated[
        bool,
        typer.Option(
            "--measure/--no-measure",
            help="--no-measure: learn only from the finished runs of --results-dir (no "
            "timing of its own: for a machine busy with runs, whose short measurement would "
            "be slowed by them and slow them).",
        ),
    ] = True,
    device: DeviceOpt = "auto",
    as_json: JsonOpt = False,
) -> None:
    """Measure this machine's rates (about one minute; two with Atari) and save them in
    this user's rates cache, which every later estimate (`run`, `--dry-run`, `list`) uses
    on this machine. Finished runs of --results-dir made on this CPU count too (their own
    clocks; they win over the short measurement), with their episode lengths."""
    import time

    from practicecli.bench import calibrate as bench
    from practicecli.results import store
    from practicecli.results.provenance import cpu_id, cpu_info, describe_cpu
    from practicecli.run.devices import resolve_device

    for e in env or []:
        check_env(e)
    t0 = time.monotonic()
    root = results_dir if results_dir is not None else Path("results")
    if results_dir is not None:
        existing_store(results_dir, "--results-dir")
    before = costs.rates()
    if measure:
        measured = bench.calibrate(resolve_device(device), atari, note=lambda m: err.print(
            f"measured {m}", markup=False, highlight=False), envs=env)  # fmt: skip
    else:
        measured = []
    today = time.strftime("%Y-%m-%d")
    key = costs.machine_key()
    entries: dict[str, Any] = {}
    for r in measured:
        entry = {"value": r["value"], "machine": key, "date": today, "source": r["source"]}
        if r["env"] is None:
            entries[r["kind"]] = entry
        else:
            entries.setdefault(r["kind"], {})[r["env"]] = entry
    from_runs: dict[str, Any] = {}
    if (root / "runs").is_dir():
        results = store.Store(root)
        from_runs = costs.store_rates(results, describe_cpu(*cpu_info()), cpu_id())
        for kind, envs in from_runs.items():
            entries.setdefault(kind, {}).update(envs)
        lengths = costs.episode_lengths(results)
        if lengths:
            from_runs["steps_per_episode"] = costs.episode_entries(lengths, str(root))
            entries.setdefault("steps_per_episode", {}).update(from_runs["steps_per_episode"])
    if env:  # --env: the store's runs of other environments do not count either
        for kind in ("seconds_per_env_step", "seconds_per_practice_step", "steps_per_episode"):
            if kind in entries:  # steps_per_episode's keys are env@cap[@reading]
                entries[kind] = {k: v for k, v in entries[kind].items() if k.split("@")[0] in env}
        entries = {k: v for k, v in entries.items() if v}
    if not measure and not entries:
        cpu = describe_cpu(*cpu_info())
        raise PracticeError(
            f"--no-measure: no finished runs made on this CPU ({cpu}) in {root}"
            + (f" for --env {', '.join(env)}" if env else "")
            + "; name a store that has some with --results-dir, or measure (drop --no-measure)"
        )
    path = costs.save_machine_rates(entries)
    rows = []
    for kind, value in entries.items():
        by_env: dict[str | None, Any] = {None: value} if "value" in value else dict(value)
        for where, e in by_env.items():
            old = before.get(kind, {})
            old = old if where is None else old.get(where, {})
            rows.append({"kind": kind, "env": where or "-", "value": e["value"],
                         "was": old.get("value", "-"), "source": e["source"]})  # fmt: skip
    if as_json:
        sys.stdout.write(json.dumps({"machine": key, "cache": str(path), "rates": rows}) + "\n")
    else:
        table = PlainTable(title=f"Rates of this machine ({key})")
        for col in ("kind", "env", "seconds", "was", "source"):
            table.add_column(col)
        for r in rows:
            table.add_row(r["kind"], r["env"], f"{r['value']:.4g}", str(r["was"]), r["source"])
        out.print(table)
    err.print(
        f"saved to {path} in {time.monotonic() - t0:.0f} s; estimates on this machine now "
        "use these rates",
        markup=False,
        highlight=False,
        soft_wrap=True,
    )
