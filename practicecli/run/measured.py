"""What a run's own clock says it cost per unit of work: a finished run's whole phases
(``measured_rates``), or what an unfinished one has saved so far (``progress_rates``).
``costs.store_rates`` takes the median over a store's runs of this CPU."""

from __future__ import annotations

from typing import Any

from practicecli.errors import RunFailure
from practicecli.results import store
from practicecli.specs.config import RunSpec
from practicecli.specs.methods import Collect, Practice, build_schedule

# An unfinished run's rate of a kind counts once it has this many seconds of that kind:
# a phase's first seconds (a resume's loading, learning not yet started) are no rate.
MIN_PROGRESS_S = 300.0


def readable_manifests(results: store.Store) -> tuple[list[store.Manifest], list[str]]:
    """The manifests of ``results`` that read, and the run directories whose manifest is
    corrupt: one bad run leaves the others' rates standing (the plan line names it)."""
    good: list[store.Manifest] = []
    bad: list[str] = []
    for d in results.run_dirs():
        try:
            m = d.manifest()
        except RunFailure:
            bad.append(d.name)
            continue
        if m is not None:
            good.append(m)
    return good, bad


def _per_env_step(spec: RunSpec, train_s: float, steps: int) -> float:
    """Seconds per RL env step (Atari: steps before learning starts count 1/20, as in
    the estimate)."""
    atari = spec.schedule.budget_unit != "episodes"
    starts = min(spec.dqn.learning_starts, steps) if atari else 0
    return round(train_s / (steps - starts + starts / 20), 6)


def _with_machine(out: dict[str, Any], m: store.Manifest) -> dict[str, Any]:
    if out:
        out["torch_threads"] = m.threads
        out["cpus"] = m.cpus()
    return out


def measured_rates(m: store.Manifest) -> dict[str, Any]:
    """What a finished run's own clock says it cost per unit, by phase kind: seconds per
    RL env step, per practice gradient step and per collected transition; with the
    torch threads and the CPU it ran on. {} where a run has no phase times."""
    wall, spec = m.counters.phase_wall_s, m.spec
    if not wall or spec is None:
        return {}
    phases = build_schedule(spec)
    practice_steps = sum(p.grad_steps for p in phases if isinstance(p, Practice))
    collect_steps = sum(p.transitions for p in phases if isinstance(p, Collect))
    out: dict[str, Any] = {}
    steps = m.counters.env_step
    if wall.get("train") and steps:
        out["seconds_per_env_step"] = _per_env_step(spec, wall["train"], steps)
    if wall.get("practice") and practice_steps:
        out["seconds_per_practice_step"] = round(wall["practice"] / practice_steps, 6)
    if wall.get("collect") and collect_steps:
        out["seconds_per_collect_step"] = round(wall["collect"] / collect_steps, 7)
    return _with_machine(out, m)


def progress_rates(m: store.Manifest) -> dict[str, Any]:
    """What an unfinished run has cost so far, per unit: the seconds of its practice and
    RL phases over the practice updates and RL env steps it has saved (the manifest's
    counters and phase seconds are both those of its latest checkpoint), each kind once
    it has ``MIN_PROGRESS_S`` seconds. A maze16 paper run takes longer than a session:
    the estimates of its seeds still to come can rest on this CPU's own clock before
    any run finishes. {} for a finished or failed run."""
    c, spec = m.counters, m.spec
    if m.status not in ("running", "interrupted") or spec is None:
        return {}
    wall = c.phase_wall_s or {}
    out: dict[str, Any] = {}
    if wall.get("train", 0.0) >= MIN_PROGRESS_S and c.env_step:
        out["seconds_per_env_step"] = _per_env_step(spec, wall["train"], c.env_step)
    if wall.get("practice", 0.0) >= MIN_PROGRESS_S and c.practice_updates:
        out["seconds_per_practice_step"] = round(wall["practice"] / c.practice_updates, 6)
    return _with_machine(out, m)
