"""Exploration schedules: ε as a function of RL episodes or RL env steps."""

from __future__ import annotations

import numpy as np

from practicecli.specs.config import EpsilonConfig


def epsilon(cfg: EpsilonConfig, rl_episode: int, rl_env_step: int) -> float:
    """ε for the next action.

    exponential (Table 5.1): ε = max(end, start * decay**n), where n counts RL episodes
    (clock episode) or RL env steps (clock step), both from 0 (the first action of a run
    has ε = start).
    linear (Fig. 5.6): ε falls from start to end over decay_steps RL env steps, then stays.
    """
    if cfg.kind == "exponential":
        n = rl_episode if cfg.clock == "episode" else rl_env_step
        return max(cfg.end, cfg.start * cfg.decay**n)
    frac = min(1.0, rl_env_step / cfg.decay_steps)
    return cfg.start + frac * (cfg.end - cfg.start)


def epsilon_array(cfg: EpsilonConfig, rl_episode: int, rl_env_steps: np.ndarray) -> np.ndarray:
    """``epsilon`` for many independent runs at once (the oracle's replicates): one RL
    episode index shared by all, one RL env step count each."""
    steps = np.asarray(rl_env_steps, dtype=float)
    if cfg.kind == "exponential":
        if cfg.clock == "episode":
            return np.full(steps.shape, max(cfg.end, cfg.start * cfg.decay**rl_episode))
        return np.maximum(cfg.end, cfg.start * np.power(cfg.decay, steps))
    frac = np.minimum(1.0, steps / cfg.decay_steps)
    return cfg.start + frac * (cfg.end - cfg.start)
