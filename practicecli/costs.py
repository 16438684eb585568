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

from practicecli import files, store
from practicecli.config import RunSpec
from practicecli.methods import Collect, Practice, Train, build_schedule, size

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


def rates() -> dict[str, Any]:
    """The rates file: ``PRACTICE_RATES`` if set and present, else the packaged one."""
    path = rates_path()
    if path is not None and path.exists():
        return json.loads(path.read_text())  # type: ignore[no-any-return]
    text = resources.files("practicecli.data").joinpath("rates.json").read_text()
    return json.loads(text)  # type: ignore[no-any-return]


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
        if m.status != "done" or not m.spec:
            continue
        spec = m.run_spec()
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


def save_episode_lengths(path: Path, rows: list[dict[str, Any]], source: str) -> None:
    """Record measured episode lengths in a rates file, starting from the current rates."""
    table = json.loads(path.read_text()) if path.exists() else rates()
    known = table.setdefault("steps_per_episode", {})
    for r in rows:
        known[_episode_key(r["env"], r["cap"], r["reading"])] = {
            "value": r["steps_per_episode"],
            "machine": "-",
            "date": time.strftime("%Y-%m-%d"),
            "source": f"{r['steps']:,} steps / {r['episodes']:,} episodes of {r['runs']} finished "
            f"run{'' if r['runs'] == 1 else 's'} in {source}",
        }
    files.write_json(path, table)


def bf16_slowdown(force: bool = False) -> float:
    """How many times slower a bf16 run's arithmetic is on this CPU than fp32: the
    measured factor where bf16 is emulated (no AVX-512 BF16 or AMX), else 1
    (``force``: the factor regardless, for the warning's words)."""
    from practicecli.devices import bf16_missing

    if not force and not bf16_missing():
        return 1.0
    return float(rates().get("bf16_emulated_slowdown", {"value": 1.0})["value"])


def phase_seconds(spec: RunSpec) -> list[float] | None:
    """A rough cost of each phase of the spec's schedule, in order, on the machine the
    rates were measured on (None where a rate is missing). Atari steps before learning
    starts do no update: 1/20 of the cost."""
    table = rates()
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


def estimate_seconds(spec: RunSpec, phase: int = 0, progress: int = 0) -> float | None:
    """A rough cost of one run, or of what is left of it from ``progress`` units into
    phase ``phase`` (a resumed run's manifest counters), on the machine the rates were
    measured on; None where a rate is missing. Within a phase the cost is taken as even
    (early RL episodes, before the agent learns, are in fact the longer ones)."""
    per_phase = phase_seconds(spec)
    if per_phase is None:
        return None
    if phase >= len(per_phase):
        return 0.0
    total, _ = size(build_schedule(spec)[phase])
    left = 1.0 - min(progress, total) / total if total else 1.0
    return per_phase[phase] * left + sum(per_phase[phase + 1 :])


def worker_efficiency() -> float:
    """A run's speed in one of several 1-thread workers, relative to one run alone."""
    return float(rates()["worker_efficiency"]["value"])


def rates_words() -> str:
    """Which rates the estimates rest on, in words for a table title or a plan line."""
    return f"at the rates measured on {rates_machine()}"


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
