"""Profiles: the shrunk budgets of ``quick`` and ``smoke`` over the thesis's numbers
(``paper.paper_spec``), and ``resolve``, which puts a spec together: paper numbers,
under a reading of the open settings, shrunk by a profile, then the user's ``--set``
overrides. Smaller profiles shrink budgets only."""

from __future__ import annotations

import dataclasses

from practicecli.errors import UsageError
from practicecli.specs import readings, variants
from practicecli.specs.config import (
    MAZE_ENVS,
    PROFILES,
    RunSpec,
    flatten,
)
from practicecli.specs.overrides import apply_overrides
from practicecli.specs.paper import paper_spec
from practicecli.specs.readings import Reading

# Smoke games' move caps: 6 games of 20 moves on 8x8 (the shortest path is 14) make 120
# env steps, 70 DQN updates after the 50 of warm-up. maze16's 160x160 input makes a
# 16,384 x 512 dense layer, four times maze8's, so each of its updates costs about four
# times as much (six times on a CPU without AVX-512): half as long, 60 steps, 10 updates.
SMOKE_MAZE_CAP = {"maze8": 20, "maze16": 10}
# Smoke practice updates (initial, per iteration). maze16's practice head predicts 4 x
# 3 x 160 x 160 values from 512 (157M weights): one update with Adam costs 1.5-3 s on
# one CPU thread, so maze16 makes one of each, enough to exercise every phase.
SMOKE_MAZE_PRACTICE = {"maze8": (4, 2), "maze16": (1, 1)}


def _shrink(spec: RunSpec, profile: str) -> RunSpec:
    if profile == "paper":
        return spec
    maze = spec.env.id in MAZE_ENVS
    if profile == "quick" and maze:
        # A third of the RL budget with a per-episode ε schedule compressed to match
        # (ε at the last episode is the paper's 0.99**300; a per-step ε is left as it
        # is), episodes cut at 150 moves (the shortest paths are 14 and 22), and a
        # tenth of the practice data and steps.
        eps = spec.dqn.epsilon
        if eps.kind == "exponential" and eps.clock == "episode":
            eps = dataclasses.replace(eps, decay=eps.decay**3)
        return dataclasses.replace(
            spec,
            profile=profile,
            env=dataclasses.replace(spec.env, max_episode_steps=150),
            dqn=dataclasses.replace(spec.dqn, epsilon=eps),
            practice=dataclasses.replace(
                spec.practice, memory_size=1_000, initial_steps=300, iteration_steps=30
            ),
            schedule=dataclasses.replace(
                spec.schedule,
                rl_budget=100,
                iteration_rl=7,
                shared_initial_rl=7,
                shared_initial_practice=75,
            ),
            checkpoint_interval_s=120.0,
        )
    if profile == "smoke" and maze:
        initial, per_iteration = SMOKE_MAZE_PRACTICE[spec.env.id]
        return dataclasses.replace(
            spec,
            profile=profile,
            env=dataclasses.replace(spec.env, max_episode_steps=SMOKE_MAZE_CAP[spec.env.id]),
            practice=dataclasses.replace(
                spec.practice,
                memory_size=200,
                initial_steps=initial,
                iteration_steps=per_iteration,
            ),
            schedule=dataclasses.replace(
                spec.schedule,
                rl_budget=6,
                n_iter=2,
                iteration_rl=2,
                shared_initial_rl=2,
                shared_initial_practice=2,
            ),
            log_interval=10,
            checkpoint_phase_ends="none",
        )
    return _shrink_atari(spec, profile)


def _shrink_atari(spec: RunSpec, profile: str) -> RunSpec:
    """Atari budgets divided: quick (1/20 RL, 1/200 practice) fits a CPU afternoon per
    run; smoke is a few hundred steps with games cut short, for tests."""
    d, p, s = spec.dqn, spec.practice, spec.schedule
    if profile == "quick":
        return dataclasses.replace(
            spec,
            profile=profile,
            dqn=dataclasses.replace(
                d,
                replay_capacity=100_000,
                epsilon=dataclasses.replace(d.epsilon, decay_steps=d.epsilon.decay_steps // 20),
            ),
            practice=dataclasses.replace(p, memory_size=10_000, initial_steps=5_000),
            schedule=dataclasses.replace(
                s,
                rl_budget=100_000,
                iteration_rl=25_000,
                shared_initial_rl=25_000,
                shared_initial_practice=1_250,
                early_stop_patience=25_000,
            ),
            checkpoint_interval_s=600.0,
        )
    return dataclasses.replace(
        spec,
        profile=profile,
        env=dataclasses.replace(spec.env, max_episode_steps=150),
        dqn=dataclasses.replace(
            d,
            replay_capacity=1_000,
            learning_starts=200,
            target_update_env_steps=100,
            epsilon=dataclasses.replace(d.epsilon, decay_steps=400),
        ),
        practice=dataclasses.replace(p, memory_size=300, initial_steps=3, iteration_steps=2),
        schedule=dataclasses.replace(
            s,
            rl_budget=400,
            n_iter=2,
            iteration_rl=150,
            shared_initial_rl=150,
            shared_initial_practice=2,
            early_stop_patience=200,
        ),
        eval=dataclasses.replace(spec.eval, final_episodes=2),
        checkpoint_interval_s=600.0,
        checkpoint_phase_ends="none",
        log_interval=10,
    )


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
