"""The four methods of Chapter 4 as phase schedules: data, run by one engine.

A schedule is a list of phases. Adding a method means writing its list here.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, cast

from practicecli.specs.config import RunSpec

Net = Literal["practice", "q"]
Memory = Literal["practice_memory", "replay"]


@dataclass(frozen=True)
class Collect:
    """Take uniformly random actions; store (s, a, s') in the practice memory."""

    transitions: int  # env steps


@dataclass(frozen=True)
class Practice:
    """Adam steps on MSE(f(s)[a], Δs) over minibatches of a memory."""

    grad_steps: int  # gradient steps
    memory: Memory


@dataclass(frozen=True)
class Transfer:
    """Copy the named torso layers from one network into the other (Eq. 4.2, 4.3)."""

    source: Net
    dest: Net
    layers: tuple[str, ...]


@dataclass(frozen=True)
class Freeze:
    """Lock the named layers of one or both networks for the rest of the run."""

    layers: tuple[str, ...]
    networks: tuple[Net, ...] = ("q", "practice")


@dataclass(frozen=True)
class Train:
    """DQN training for an amount of RL episodes or RL env steps."""

    amount: int  # in `unit`
    unit: Literal["episodes", "env_steps"]


Phase = Collect | Practice | Transfer | Freeze | Train


def describe(phase: Phase) -> str:
    """A short human name for progress bars and logs."""
    if isinstance(phase, Collect):
        return f"collect {phase.transitions} random transitions"
    if isinstance(phase, Practice):
        src = "practice memory" if phase.memory == "practice_memory" else "shared replay"
        return f"practice {phase.grad_steps} steps ({src})"
    if isinstance(phase, Transfer):
        return f"transfer {','.join(phase.layers)} {phase.source} -> {phase.dest}"
    if isinstance(phase, Freeze):
        which = "" if len(phase.networks) == 2 else f" ({phase.networks[0]} only)"
        return f"freeze {','.join(phase.layers)}{which}"
    return f"train {phase.amount} {phase.unit.replace('_', ' ')}"


def size(phase: Phase) -> tuple[int, str]:
    """How much a phase does, in its unit: (transitions, "steps"), (gradient steps,
    "updates"), (episodes or env steps of RL); (0, "") for a transfer or a freeze."""
    if isinstance(phase, Collect):
        return phase.transitions, "steps"
    if isinstance(phase, Practice):
        return phase.grad_steps, "updates"
    if isinstance(phase, Train):
        return phase.amount, "episodes" if phase.unit == "episodes" else "steps"
    return 0, ""


def describe_position(schedule: Sequence[Phase], phase: int, progress: int) -> str:
    """Where a run stands: ``phase 3/5 (practice 300 steps (practice memory)), 120/300``."""
    n = len(schedule)
    if phase >= n:
        return f"the end of its {n} phases"
    p = schedule[phase]
    total, unit = size(p)
    done = f", {progress}/{total}" if unit else ""
    return f"phase {phase + 1}/{n} ({describe(p)}){done}"


def _freeze(spec: RunSpec) -> list[Phase]:
    """The lock of ``iteration_frozen`` in the chosen networks (none if nothing is frozen)."""
    s = spec.schedule
    if not s.iteration_frozen:
        return []
    which = s.freeze_networks
    nets: tuple[Net, ...] = ("q", "practice") if which == "both" else (cast(Net, which),)
    return [Freeze(s.iteration_frozen, nets)]


def _iterations(spec: RunSpec, first_rl: int, rounds: int, memory: Memory) -> list[Phase]:
    """Short RL training, then Q -> practice, short practice, practice -> Q; repeated.

    Every method gets the same RL budget: the iterations stop when it is spent
    (N_iter is a cap), and whatever the cap leaves is trained at the end. With
    ``freeze_start = first_short_practice`` the lock comes before the first short
    practice instead of after the initial transfer.
    """
    s = spec.schedule
    unit = s.budget_unit
    remaining = s.rl_budget - first_rl
    phases: list[Phase] = []
    late_freeze = _freeze(spec) if s.freeze_start == "first_short_practice" else []
    for _ in range(rounds):
        if remaining <= 0:
            break
        amount = min(s.iteration_rl, remaining)
        phases.append(Train(amount, unit))
        remaining -= amount
        if remaining <= 0:
            break  # nothing would see the practice that follows
        phases += late_freeze
        late_freeze = []
        phases += [
            Transfer("q", "practice", s.iteration_transfer),
            Practice(spec.practice.iteration_steps, memory),
            Transfer("practice", "q", s.iteration_transfer),
        ]
    if remaining > 0:
        phases.append(Train(remaining, unit))
    return phases


def build_schedule(spec: RunSpec) -> tuple[Phase, ...]:
    """The phases of ``spec.method``, in order (docs/methods.md's method table). Built
    once per spec and shared: the engine, the cost estimate, the compile decision and
    the records all read the same tuple (phases are frozen, so nobody can change it)."""
    return _schedule(spec)


@functools.lru_cache(maxsize=256)
def _schedule(spec: RunSpec) -> tuple[Phase, ...]:
    return tuple(_phases(spec))


def _phases(spec: RunSpec) -> list[Phase]:
    s, p = spec.schedule, spec.practice
    unit = s.budget_unit
    if spec.method == "base":
        return [Train(s.rl_budget, unit)]
    if spec.method == "one-step":
        return [
            Collect(p.memory_size),
            Practice(p.initial_steps, "practice_memory"),
            Transfer("practice", "q", s.initial_transfer),
            *(_freeze(spec) if s.lock_after_transfer else []),
            Train(s.rl_budget, unit),
        ]
    if spec.method == "iterative":
        phases: list[Phase] = [
            Collect(p.memory_size),
            Practice(p.initial_steps, "practice_memory"),
            Transfer("practice", "q", s.initial_transfer),
        ]
        if s.freeze_start == "initial_transfer":
            phases += _freeze(spec)
        return phases + _iterations(spec, 0, s.n_iter, "practice_memory")
    if spec.method == "shared":
        first = min(s.shared_initial_rl, s.rl_budget)
        phases = [Train(first, unit)]
        if first < s.rl_budget:
            phases += [
                Transfer("q", "practice", s.initial_transfer),
                Practice(s.shared_initial_practice, "replay"),
                Transfer("practice", "q", s.initial_transfer),
            ]
            if s.freeze_start == "initial_transfer":
                phases += _freeze(spec)
        return phases + _iterations(spec, first, max(0, s.n_iter - 1), "replay")
    raise ValueError(f"unknown method {spec.method!r}")


def needs_practice_network(spec: RunSpec) -> bool:
    return spec.method != "base"
