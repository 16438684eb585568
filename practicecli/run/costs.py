"""What a run costs: its steps, counted from its phase schedule, times measured rates.

The steps come from ``methods.build_schedule`` (so a method's cost cannot disagree with
what the engine will run); the rates come from a data file that ``practice bench
throughput --save-rates`` and ``practice bench practice --save-rates`` write, each entry
with the machine and date it was measured on: ``practicecli/data/rates.json`` by
default, or the file ``PRACTICE_RATES`` names.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from practicecli.results import files, store
from practicecli.run.measured import measured_rates, progress_rates, readable_manifests
from practicecli.specs.config import RunSpec
from practicecli.specs.methods import Collect, Practice, Train, build_schedule, size

RATES_ENV = "PRACTICE_RATES"


@dataclass(frozen=True)
class StepCounts:
    """The work of one run, by kind, in its units."""

    collect_env_steps: int  # random-action transitions for the practice memory
    practice_grad_steps: int  # practice gradient steps, every practice phase
    rl_episodes: int  # RL episodes of budgets counted in episodes (0 otherwise)
    rl_env_steps: int  # RL env steps of budgets counted in env steps (0 otherwise)


def step_counts(spec: RunSpec) -> StepCounts:
    """Count every phase of the spec's schedule."""
    phases = build_schedule(spec)
    return StepCounts(
        collect_env_steps=sum(p.transitions for p in phases if isinstance(p, Collect)),
        practice_grad_steps=sum(p.grad_steps for p in phases if isinstance(p, Practice)),
        rl_episodes=sum(p.amount for p in phases if isinstance(p, Train) and p.unit == "episodes"),
        rl_env_steps=sum(
            p.amount for p in phases if isinstance(p, Train) and p.unit == "env_steps"
        ),
    )


def rates_path() -> Path | None:
    path = os.environ.get(RATES_ENV)
    return Path(path) if path else None


CACHE_ENV = "PRACTICE_RATES_CACHE"
RATE_KINDS = ("seconds_per_env_step", "seconds_per_practice_step", "steps_per_episode")


def packaged_rates() -> dict[str, Any]:
    text = resources.files("practicecli.data").joinpath("rates.json").read_text()
    return json.loads(text)  # type: ignore[no-any-return]


def rates(results: store.Store | None = None) -> dict[str, Any]:
    """The rates the estimates use: the file ``PRACTICE_RATES`` names, if set and present
    (as it is: nothing mixed in); else the packaged ones, with the rates of the finished
    runs of ``results`` that ran on this CPU laid over them (``this_cpu_rates``), and this
    machine's own measurements over both (the user-level cache that ``practice bench
    calibrate`` writes, one section per machine)."""
    path = rates_path()
    if path is not None and path.exists():
        return json.loads(path.read_text())  # type: ignore[no-any-return]
    table = packaged_rates()
    layers = [this_cpu_rates(results)] if results is not None else []
    for mine in (*layers, machine_rates()):
        for kind in RATE_KINDS:
            table.setdefault(kind, {}).update(mine.get(kind, {}))
        for kind in ("seconds_per_collect_step", "worker_efficiency"):
            if kind in mine:
                table[kind] = mine[kind]
    return table


def this_cpu_rates(results: store.Store) -> dict[str, dict[str, Any]]:
    """``store_rates`` of ``results`` for this CPU ({} for a store with no runs): what an
    uncalibrated machine's estimates take from the runs it has already finished, and,
    for a kind no finished run gives, from its unfinished runs so far."""
    from practicecli.results.provenance import cpu_id, cpu_info, describe_cpu

    if not results.runs.is_dir():
        return {}
    return store_rates(results, describe_cpu(*cpu_info()), cpu_id(), unfinished=True)


def cache_path() -> Path:
    """This user's rates cache: ``PRACTICE_RATES_CACHE``, else under XDG_CACHE_HOME
    (default ~/.cache) as practicecli/rates.json."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "practicecli" / "rates.json"


def machine_key() -> str:
    """This machine as the cache knows it: the CPU in a few words, its family and model
    where known (one name covers CPUs of very different speeds), and its cores."""
    from practicecli.results.provenance import cpu_id, cpu_info, describe_cpu

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    ident = cpu_id()
    return f"{describe_cpu(*cpu_info())}, {ident + ', ' if ident else ''}{cores} cores"


def _read_cache() -> dict[str, Any]:
    """The cache file as data ({} if missing or unreadable: it is only ever a speed-up)."""
    try:
        data = json.loads(cache_path().read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def machine_rates() -> dict[str, Any]:
    """This machine's section of the cache ({} where it was never calibrated)."""
    section = _read_cache().get("machines", {}).get(machine_key(), {})
    return section if isinstance(section, dict) else {}


def save_machine_rates(entries: dict[str, Any]) -> Path:
    """Lay ``entries`` (kind -> env -> entry, or kind -> entry) over this machine's
    section of the cache; other machines' sections are kept."""
    data = _read_cache()
    data["about"] = "Rates measured on each machine by `practice bench calibrate` (costs.py)."
    section = data.setdefault("machines", {}).setdefault(machine_key(), {})
    for kind, value in entries.items():
        if kind in RATE_KINDS:
            section.setdefault(kind, {}).update(value)
        else:
            section[kind] = value
    path = cache_path()
    files.write_json(path, data)
    return path


def _value(entry: dict[str, Any] | None) -> float | None:
    return None if entry is None else float(entry["value"])


def _episode_key(env: str, cap: int, reading: str) -> str:
    return f"{env}@{cap}" if reading == "literal" else f"{env}@{cap}@{reading}"


def steps_per_episode(env: str, cap: int, table: dict[str, Any], reading: str = "literal") -> float:
    """Mean RL env steps per training episode for this env, episode cap and reading.

    How long episodes are depends on the reading (a per-step ε leaves an untrained agent
    greedy within a few hundred steps, so its early episodes run to the cap): measured
    for this reading at this cap; else at another cap, as the same share of the cap;
    else the literal reading's figure the same way; else the cap itself (every episode
    to the cap, the most it can cost)."""
    known = table.get("steps_per_episode", {})
    for r in dict.fromkeys((reading, "literal")):
        if _episode_key(env, cap, r) in known:
            return float(known[_episode_key(env, cap, r)]["value"])
        for other in (500, 150, 50):
            entry = known.get(_episode_key(env, other, r))
            if entry is not None:
                return min(float(cap), float(entry["value"]) / other * cap)
    return float(cap)


def episode_lengths(results: store.Store) -> list[dict[str, Any]]:
    """Mean RL env steps per training episode of the finished runs of a store, per
    (env, episode cap, reading), for ``practice bench episodes``."""
    groups: dict[tuple[str, int, str], list[tuple[int, int]]] = {}
    for m in results.manifests():
        spec = m.spec
        if not m.is_done or spec is None:
            continue
        if spec.schedule.budget_unit != "episodes":
            continue
        assert m.dir is not None
        rows = store.RunDir(m.dir).episodes()
        train = rows[rows["kind"] == "train"]
        key = (m.env, spec.env.max_episode_steps, m.reading)
        groups.setdefault(key, []).append((int(train["length"].sum()), len(train)))
    out = []
    for (env, cap, reading), runs in sorted(groups.items()):
        steps, episodes = sum(s for s, _ in runs), sum(e for _, e in runs)
        out.append({
            "env": env, "cap": cap, "reading": reading, "runs": len(runs),
            "steps": steps, "episodes": episodes, "steps_per_episode": round(steps / episodes, 1),
        })  # fmt: skip
    return out


def episode_entries(rows: list[dict[str, Any]], source: str) -> dict[str, Any]:
    """``episode_lengths`` rows as rates entries (key env@cap[@reading])."""
    return {
        _episode_key(r["env"], r["cap"], r["reading"]): {
            "value": r["steps_per_episode"],
            "machine": "-",
            "date": time.strftime("%Y-%m-%d"),
            "source": f"{r['steps']:,} steps / {r['episodes']:,} episodes of {r['runs']} finished "
            f"run{'' if r['runs'] == 1 else 's'} in {source}",
        }
        for r in rows
    }


def save_episode_lengths(path: Path, rows: list[dict[str, Any]], source: str) -> None:
    """Record measured episode lengths in a rates file, starting from the current rates."""
    table = json.loads(path.read_text()) if path.exists() else rates()
    table.setdefault("steps_per_episode", {}).update(episode_entries(rows, source))
    files.write_json(path, table)


def bf16_slowdown(force: bool = False) -> float:
    """How many times slower a bf16 run's arithmetic is on this CPU than fp32: the
    measured factor where bf16 is emulated (no AVX-512 BF16 or AMX), else 1
    (``force``: the factor regardless, for the warning's words)."""
    from practicecli.run.devices import bf16_missing

    if not force and not bf16_missing():
        return 1.0
    return float(rates().get("bf16_emulated_slowdown", {"value": 1.0})["value"])


def bf16_warning(device: Any, precision: str) -> str | None:
    """One line for bf16 asked for on a CPU that emulates it (no AVX-512 BF16 or AMX),
    else None."""
    from practicecli.results.provenance import cpu_info
    from practicecli.run.devices import bf16_missing

    missing = bf16_missing()
    if precision != "bf16" or device.type != "cpu" or not missing:
        return None
    return (
        f"warning: --precision bf16 on {cpu_info()[0]}, which has no {' or '.join(missing)}: "
        f"bf16 is emulated here, about {bf16_slowdown(force=True):g}x slower than fp32 "
        "(the estimates count it)"
    )


def phase_seconds(spec: RunSpec, table: dict[str, Any] | None = None) -> list[float] | None:
    """A rough cost of each phase of the spec's schedule, in order, on the machine the
    rates were measured on (None where a rate is missing): at ``table``'s rates, default
    ``rates()``. Atari steps before learning starts do no update: 1/20 of the cost."""
    table = rates() if table is None else table
    env = spec.env.id
    step = _value(table["seconds_per_env_step"].get(env))
    practice = _value(table["seconds_per_practice_step"].get(env))
    if step is None or practice is None:
        return None
    if spec.precision == "bf16":  # emulated bf16: every update is that much slower
        slow = bf16_slowdown()
        step, practice = step * slow, practice * slow
    collect = float(table["seconds_per_collect_step"]["value"])
    episode = steps_per_episode(env, spec.env.max_episode_steps, table, spec.reading)
    starts_left = spec.dqn.learning_starts  # counted once, over the run's RL env steps
    out: list[float] = []
    for p in build_schedule(spec):
        if isinstance(p, Collect):
            out.append(p.transitions * collect)
        elif isinstance(p, Practice):
            out.append(p.grad_steps * practice)
        elif isinstance(p, Train) and p.unit == "episodes":
            out.append(p.amount * episode * step)
        elif isinstance(p, Train):
            starts = min(starts_left, p.amount)
            starts_left -= starts
            out.append((p.amount - starts + starts / 20) * step)
        else:  # a transfer or a freeze
            out.append(0.0)
    return out


def estimate_seconds(
    spec: RunSpec, phase: int = 0, progress: int = 0, table: dict[str, Any] | None = None
) -> float | None:
    """A rough cost of one run, or of what is left of it from ``progress`` units into
    phase ``phase`` (a resumed run's manifest counters), on the machine the rates were
    measured on (``table``, default ``rates()``); None where a rate is missing. Within a
    phase the cost is taken as even (early RL episodes, before the agent learns, are in
    fact the longer ones)."""
    per_phase = phase_seconds(spec, table)
    if per_phase is None:
        return None
    if phase >= len(per_phase):
        return 0.0
    total, _ = size(build_schedule(spec)[phase])
    left = 1.0 - min(progress, total) / total if total else 1.0
    return per_phase[phase] * left + sum(per_phase[phase + 1 :])


def worker_efficiency(table: dict[str, Any] | None = None) -> float:
    """A run's speed in one of several 1-thread workers, relative to one run alone."""
    return float((rates() if table is None else table)["worker_efficiency"]["value"])


def rates_words(results: store.Store | None = None) -> str:
    """Which rates the estimates rest on (``rates(results)``), in words for a table
    title or a plan line."""
    if rates_path() is not None and rates_path().exists():  # type: ignore[union-attr]
        return f"at the rates of {rates_path()} (PRACTICE_RATES)"
    mine = machine_rates()
    if mine:
        dates = sorted(
            e.get("date", "?")
            for kind in RATE_KINDS
            for e in mine.get(kind, {}).values()
            if isinstance(e, dict)
        )
        when = f", calibrated {dates[-1]}" if dates else ""
        return f"at this machine's own rates ({machine_key()}{when})"
    runs = this_cpu_rates(results) if results is not None else {}
    bad = readable_manifests(results)[1] if results is not None and results.runs.is_dir() else []
    left_out = f"; left out: the corrupt manifest of {', '.join(bad)}" if bad else ""
    if runs:
        so_far: dict[str, bool] = {}  # env: whether a rate of it is an unfinished run's
        for by_env in runs.values():
            for env, e in by_env.items():
                so_far[env] = so_far.get(env, False) or "unfinished" in e["source"]
        envs = [f"{env} so far" if so_far[env] else env for env in sorted(so_far)]
        return (
            f"at the rates of this CPU's {'runs' if any(so_far.values()) else 'finished runs'} "
            f"in {results.root} "  # type: ignore[union-attr]
            f"({', '.join(envs)}; elsewhere those measured on {rates_machine()}, "
            f"not this machine{left_out})"
        )
    return (
        f"at the rates measured on {rates_machine()}, not this machine "
        f"(`practice bench calibrate` measures this one in about a minute{left_out})"
    )


def rates_machine() -> str:
    """Where the maze8 env-step rate was measured (what the estimates mostly rest on)."""
    e = rates()["seconds_per_env_step"].get("maze8", {})
    return f"{e.get('machine', '?')}, {e.get('date', '?')}"


def save_rate(path: Path, kind: str, env: str, seconds: float, machine: dict[str, Any],
              source: str) -> None:  # fmt: skip
    """Record one measured rate (``kind``: seconds_per_env_step or
    seconds_per_practice_step) in a rates file, starting from the current rates."""
    table = json.loads(path.read_text()) if path.exists() else rates()
    cpu = machine.get("cpu", "?")
    flags = ", ".join(f for f in ("avx2", "avx512", "amx") if machine.get(f)) or "no AVX2"
    table.setdefault(kind, {})[env] = {
        "value": round(seconds, 6),
        "machine": f"{cpu} ({flags}), {machine.get('cores', '?')} cores, "
        f"{machine.get('threads', '?')} torch threads",
        "date": machine.get("date", time.strftime("%Y-%m-%d")),
        "source": source,
    }
    files.write_json(path, table)


def store_rates(
    results: store.Store, machine: str, cpu_id: str | None = None, unfinished: bool = False
) -> dict[str, dict[str, Any]]:
    """Rates from the finished runs of a store that ran whole on this CPU (``machine``
    as ``provenance.describe_cpu`` words it), as cache entries: per kind and env, the
    median over runs. A run of fewer torch threads than this machine has cores ran as
    one of several workers: its rate is brought to "alone" by the worker efficiency.

    ``cpu_id`` (``provenance.cpu_id``, "family 25 model 1"): one CPU name covers CPUs
    of very different speeds (an EPYC of family 23 against one of 25), so where runs
    whose every session recorded this family and model give a rate, only they count;
    runs of another family and model never do; runs that predate the record count where
    no exact run gives that rate. ``unfinished``: where no finished run gives a rate,
    the unfinished runs of this family and model give it from what they have saved so
    far (``measured.progress_rates``)."""
    import statistics

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    exact: dict[tuple[str, str], list[float]] = {}
    named: dict[tuple[str, str], list[float]] = {}
    going: dict[tuple[str, str], list[float]] = {}
    for m in readable_manifests(results)[0]:  # a corrupt manifest gives no rate
        if m.status == "done":
            r = m.rates or measured_rates(m)  # runs banked before rates were recorded
        elif unfinished and cpu_id is not None:
            r = progress_rates(m)
        else:
            continue
        if not r or r.get("cpus") != [machine]:
            continue
        ids = {s.get("cpu_id") for s in m.sessions}
        if cpu_id is not None and ids == {cpu_id}:
            seen = exact if m.status == "done" else going
        elif ids <= {None} and m.status == "done":  # no session says: the name is all
            seen = named
        else:  # another family and model, or a run across two
            continue
        alone = worker_efficiency() if isinstance(r["torch_threads"], int) and (
            r["torch_threads"] < (cores or 1)) else 1.0  # fmt: skip
        for kind in ("seconds_per_env_step", "seconds_per_practice_step"):
            if kind in r:
                seen.setdefault((kind, m.env), []).append(r[kind] * alone)
    out: dict[str, dict[str, Any]] = {}
    for key in sorted(exact.keys() | named.keys() | going.keys()):
        kind, env = key
        values, which, what = next(
            (got[key], w, word)
            for got, w, word in (
                (exact, f", {cpu_id}", "finished run"),
                (named, "", "finished run"),
                (going, f", {cpu_id}", "unfinished run"),
            )
            if key in got
        )
        n = len(values)
        out.setdefault(kind, {})[env] = {
            "value": round(statistics.median(values), 6),
            "machine": machine + which,
            "date": time.strftime("%Y-%m-%d"),
            "source": f"median of {n} {what}{'s' if n > 1 else ''} "
            f"{'of this family and model ' if which else ''}in {results.root}"
            f"{' (so far)' if what == 'unfinished run' else ''}",
        }
    return out
