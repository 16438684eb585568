"""Evaluation of the Q network on a second environment instance, apart from training:
the periodic greedy episodes (``eval.episodes`` every ``eval.every`` RL steps, ε = 0)
and the final evaluation after the schedule (Nature DQN's protocol for Atari). Nothing
here is stored in a replay or trained on, and no RNG of training is drawn: each
episode starts from a reset seeded by the run's seed and its index, so an evaluation
needs no checkpointed state of its own."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from practicecli.agent.learner import Learner
from practicecli.envs import registry
from practicecli.results.rows import Counters
from practicecli.run.records import RunRecords
from practicecli.specs.config import RunSpec

FINAL_EVAL_KEY = 0xF1  # in the final evaluation's seeds: apart from the periodic ones


class Evaluator:
    """The evaluation environment (built at the first evaluation) and both kinds of
    evaluation episodes, written as rows of kind ``eval``."""

    def __init__(self, spec: RunSpec, seed: int, learner: Learner, records: RunRecords) -> None:
        self.spec, self.seed = spec, seed
        self.learner, self.records = learner, records
        self._env: gym.Env[Any, Any] | None = None

    def _environment(self) -> gym.Env[Any, Any]:
        if self._env is None:
            self._env = registry.make_env(self.spec)
        return self._env

    def periodic(self, c: Counters) -> None:
        """``eval.episodes`` greedy episodes (ε = 0); their steps count as interactions,
        not RL steps (``c``: the run's counters, advanced here)."""
        env = self._environment()
        for _ in range(self.spec.eval.episodes):
            seed = int(np.random.SeedSequence([self.seed, c.eval_episodes]).generate_state(1)[0])
            total, length, term = self.learner.greedy_episode(env, seed)
            c.env_interactions += length
            c.eval_episodes += 1
            self.records.add_episode(
                self.records.episode_row(c, total, length, 0.0, bool(term), "eval")
            )

    def final(self, c: Counters, phases: int, note: Callable[[str], None], name: str) -> None:
        """``eval.final_episodes`` whole episodes of the trained Q network at
        ``eval.final_epsilon`` after the last phase, each from a reset seeded by (run
        seed, "final", index): rows of kind ``eval`` at the run's last RL step, ``phase``
        one past the schedule (``phases``). Nothing is checkpointed during it: an
        interrupted run resumes before it and evaluates again, the same."""
        ev = self.spec.eval
        if ev.final_episodes == 0:
            return
        env = self._environment()
        note(f"{name}: final evaluation, {ev.final_episodes} episodes at ε = {ev.final_epsilon:g}")
        for i in range(ev.final_episodes):
            seq = np.random.SeedSequence([self.seed, FINAL_EVAL_KEY, i])
            seed = int(seq.generate_state(1)[0])
            total, length, term = self.learner.greedy_episode(
                env, seed, ev.final_epsilon, ev.final_max_steps
            )
            c.env_interactions += length
            c.eval_episodes += 1
            row = self.records.episode_row(c, total, length, ev.final_epsilon, term, "eval")
            row["phase"] = phases  # after the schedule, also if stopped early
            self.records.add_episode(row)

    def close(self) -> None:
        if self._env is not None:
            with contextlib.suppress(Exception):
                self._env.close()
        self._env = None
