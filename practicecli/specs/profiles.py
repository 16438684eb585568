"""Profiles: the shrunk budgets of ``quick`` and ``smoke`` over the thesis's numbers
(``paper.paper_spec``), as tables of overrides per environment kind (``PROFILE_TABLES``,
the same form as the readings), and ``resolve``, which puts a spec together: paper
numbers, under a reading of the open settings, shrunk by a profile, then the user's
``--set`` overrides. Smaller profiles shrink budgets only."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from practicecli.errors import UsageError
from practicecli.specs import readings, variants
from practicecli.specs.config import PROFILES, RunSpec, flatten
from practicecli.specs.overrides import apply_overrides, replace_path
from practicecli.specs.paper import paper_spec
from practicecli.specs.readings import Reading

# The profiles as data: per environment kind ("maze", "atari"), then per environment id,
# the (key, value) rows that replace the thesis's numbers, in the keys `--set` takes. A
# value is the new number, or a ``Rule`` relative to the number it replaces. Smaller
# profiles shrink budgets only; `practice show --sources` names the profile that set a
# value.


@dataclass(frozen=True)
class Rule:
    """A value relative to the one it replaces: raised to ``power``, or divided by
    ``divide`` (floor division for an integer); only where each ``when`` key has its
    value (elsewhere the value is left as it is)."""

    power: float | None = None
    divide: int | None = None
    when: tuple[tuple[str, Any], ...] = ()

    def of(self, value: Any, flat: dict[str, Any]) -> Any:
        """``value`` under this rule, for the spec whose flat keys are ``flat``."""
        if any(flat[k] != v for k, v in self.when):
            return value
        if self.power is not None:
            return value**self.power
        if self.divide is not None:
            return value // self.divide if isinstance(value, int) else value / self.divide
        return value

    def describe(self) -> str:
        what = f"** {self.power:g}" if self.power is not None else f"/ {self.divide}"
        where = ", ".join(f"{k}={v}" for k, v in self.when)
        return f"the paper's value {what}" + (f" where {where}" if where else "")


Row = tuple[str, Any]  # (``--set`` key, value or Rule)


@dataclass(frozen=True)
class Profile:
    """One profile: what it is for, and the rows it sets on each kind of environment."""

    name: str
    why: str
    tables: dict[str, tuple[Row, ...]] = field(default_factory=dict)  # kind or env id

    def rows_for(self, env: str, kind: str) -> tuple[Row, ...]:
        """The kind's rows, then the environment's own."""
        return self.tables.get(kind, ()) + self.tables.get(env, ())

    def apply(self, spec: RunSpec) -> RunSpec:
        rows = self.rows_for(spec.env.id, "maze" if spec.env.is_maze else "atari")
        if not rows:
            return spec
        for key, value in rows:
            path = key.split(".")
            if isinstance(value, Rule):
                flat = flatten(spec)  # the rows before this one applied
                value = value.of(flat[key], flat)
            spec = replace_path(spec, path, value)
        return dataclasses.replace(spec, profile=self.name)


# quick, maze: a third of the RL budget with a per-episode ε schedule compressed to match
# (ε at the last episode is the paper's 0.99**300; a per-step ε is left as it is),
# episodes cut at 150 moves (the shortest paths are 14 and 22), and a tenth of the
# practice data and steps.
_QUICK_MAZE: tuple[Row, ...] = (
    ("env.max_episode_steps", 150),
    ("dqn.epsilon.decay", Rule(power=3, when=(("dqn.epsilon.kind", "exponential"),
                                               ("dqn.epsilon.clock", "episode")))),
    ("practice.memory_size", 1_000),
    ("practice.initial_steps", 300),
    ("practice.iteration_steps", 30),
    ("schedule.rl_budget", 100),
    ("schedule.iteration_rl", 7),
    ("schedule.shared_initial_rl", 7),
    ("schedule.shared_initial_practice", 75),
    ("checkpoint_interval_s", 120.0),
)  # fmt: skip
# quick, Atari: 1/20 of the RL budget and 1/200 of the practice; a CPU afternoon a run.
_QUICK_ATARI: tuple[Row, ...] = (
    ("dqn.replay_capacity", 100_000),
    ("dqn.epsilon.decay_steps", Rule(divide=20)),
    ("practice.memory_size", 10_000),
    ("practice.initial_steps", 5_000),
    ("schedule.rl_budget", 100_000),
    ("schedule.iteration_rl", 25_000),
    ("schedule.shared_initial_rl", 25_000),
    ("schedule.shared_initial_practice", 1_250),
    ("schedule.early_stop_patience", 25_000),
    ("checkpoint_interval_s", 600.0),
)
# smoke, maze: 6 games of at most 20 moves on 8x8 (the shortest path is 14) make 120 env
# steps, 70 DQN updates after the 50 of warm-up. maze16's 160x160 input makes a 16,384 x
# 512 dense layer, four times maze8's, so each update costs about four times as much (six
# on a CPU without AVX-512): half as long, 10 moves. maze16's practice head predicts 4 x 3
# x 160 x 160 values from 512 (157M weights): one update with Adam costs 1.5-3 s on one
# CPU thread, so maze16 makes one practice update of each kind, enough for every phase.
_SMOKE_MAZE: tuple[Row, ...] = (
    ("practice.memory_size", 200),
    ("schedule.rl_budget", 6),
    ("schedule.n_iter", 2),
    ("schedule.iteration_rl", 2),
    ("schedule.shared_initial_rl", 2),
    ("schedule.shared_initial_practice", 2),
    ("log_interval", 10),
    ("checkpoint_phase_ends", "none"),
)
_SMOKE_MAZE8: tuple[Row, ...] = (
    ("env.max_episode_steps", 20),
    ("practice.initial_steps", 4),
    ("practice.iteration_steps", 2),
)
_SMOKE_MAZE16: tuple[Row, ...] = (
    ("env.max_episode_steps", 10),
    ("practice.initial_steps", 1),
    ("practice.iteration_steps", 1),
)
# smoke, Atari: a few hundred steps with games cut short, for tests.
_SMOKE_ATARI: tuple[Row, ...] = (
    ("env.max_episode_steps", 150),
    ("dqn.replay_capacity", 1_000),
    ("dqn.learning_starts", 200),
    ("dqn.target_update_env_steps", 100),
    ("dqn.epsilon.decay_steps", 400),
    ("practice.memory_size", 300),
    ("practice.initial_steps", 3),
    ("practice.iteration_steps", 2),
    ("schedule.rl_budget", 400),
    ("schedule.n_iter", 2),
    ("schedule.iteration_rl", 150),
    ("schedule.shared_initial_rl", 150),
    ("schedule.shared_initial_practice", 2),
    ("schedule.early_stop_patience", 200),
    ("eval.final_episodes", 2),
    ("checkpoint_interval_s", 600.0),
    ("checkpoint_phase_ends", "none"),
    ("log_interval", 10),
)

PROFILE_TABLES: dict[str, Profile] = {
    p.name: p
    for p in [
        Profile("paper", "the thesis's numbers (Tables 5.1 and 5.2, Sections 5.3-5.5)"),
        Profile(
            "quick",
            "budgets shrunk to a CPU evening (maze) or afternoon per run (Atari)",
            {"maze": _QUICK_MAZE, "atari": _QUICK_ATARI},
        ),
        Profile(
            "smoke",
            "a few seconds a run, every phase exercised: for tests",
            {
                "maze": _SMOKE_MAZE,
                "maze8": _SMOKE_MAZE8,
                "maze16": _SMOKE_MAZE16,
                "atari": _SMOKE_ATARI,
            },
        ),
    ]
}


def _shrink(spec: RunSpec, profile: str) -> RunSpec:
    return PROFILE_TABLES[profile].apply(spec)


def resolve(
    env: str,
    method: str,
    profile: str,
    overrides: dict[str, str] | None = None,
    reading: Reading | str | None = None,
) -> RunSpec:
    """Paper numbers under a reading of the open settings (default: the project's
    default reading), shrunk by the profile, then the user's ``--set`` overrides.

    The spec's ``reading`` label is the reading's name while ``--set`` leaves the
    content hash alone; otherwise the name of a built-in reading with the same hash,
    or ``custom``.
    """
    if profile not in PROFILES:
        raise UsageError(f"unknown profile {profile!r} (valid: {', '.join(PROFILES)})")
    r = readings.get(reading)
    base = _resolved(r, env, method, profile)
    spec = apply_overrides(base, overrides or {})
    label = r.label_for(env)
    if spec.config_hash != base.config_hash:
        label = _named_reading_with(spec, env, method, profile) or "custom"
    return dataclasses.replace(spec, reading=label)


def _resolved(r: Reading, env: str, method: str, profile: str) -> RunSpec:
    """Paper numbers under reading ``r``, shrunk by ``profile``; a variant's changes on
    top of its method's (``variants.py``)."""
    v = variants.get(method)
    if v is None:
        return _shrink(r.apply(paper_spec(env, method)), profile)
    if env not in v.envs:
        raise UsageError(f"variant {method!r} is defined on {', '.join(v.envs)}, not {env!r}")
    spec = v.apply(_shrink(r.apply(paper_spec(env, v.method)), profile))
    return dataclasses.replace(spec, variant=v.name)


def sources(
    env: str,
    method: str,
    profile: str,
    overrides: dict[str, str] | None = None,
    reading: Reading | str | None = None,
) -> dict[str, str]:
    """Which step of ``resolve`` set each value of the spec: ``paper`` (the thesis's
    numbers), ``reading NAME``, ``profile NAME`` (a shrunk budget), ``variant NAME`` or
    ``--set``: the last step that changed it. Labels follow what they label."""
    r = readings.get(reading)
    v = variants.get(method)
    if v is not None and env not in v.envs:
        raise UsageError(f"variant {method!r} is defined on {', '.join(v.envs)}, not {env!r}")
    stages: list[tuple[str, RunSpec]] = [("paper", paper_spec(env, v.method if v else method))]
    stages.append((f"reading {r.name}", r.apply(stages[-1][1])))
    stages.append((f"profile {profile}", _shrink(stages[-1][1], profile)))
    if v is not None:
        spec = dataclasses.replace(v.apply(stages[-1][1]), variant=v.name)
        stages.append((f"variant {v.name}", spec))
    final = resolve(env, method, profile, overrides, reading)
    stages.append(("--set", dataclasses.replace(final, reading=stages[-1][1].reading)))
    flat = [(name, flatten(spec)) for name, spec in stages]
    out = {}
    for key in flat[0][1]:
        out[key] = next(
            (name for (name, now), (_, before) in zip(flat[:0:-1], flat[-2::-1], strict=True)
             if now[key] != before[key]),
            "paper",
        )  # fmt: skip
    out["reading"] = f"reading {r.name}"
    return out


def _named_reading_with(spec: RunSpec, env: str, method: str, profile: str) -> str | None:
    """The built-in reading whose resolved spec is ``spec`` (same content hash)."""
    want = spec.config_hash
    for r in readings.READINGS.values():
        if _resolved(r, env, method, profile).config_hash == want:
            return r.label_for(env)
    return None
