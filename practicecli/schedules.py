"""Exploration schedules: ε as a function of RL episodes or RL env steps."""

from __future__ import annotations

from practicecli.config import EpsilonConfig


def epsilon(cfg: EpsilonConfig, rl_episode: int, rl_env_step: int) -> float:
    """ε for the next action.

    exponential (Table 5.1): ε = max(end, start * decay**episode), episode counted from 0.
    linear (Fig. 5.6): ε falls from start to end over decay_steps RL env steps, then stays.
    """
    if cfg.kind == "exponential":
        return max(cfg.end, cfg.start * cfg.decay**rl_episode)
    frac = min(1.0, rl_env_step / cfg.decay_steps)
    return cfg.start + frac * (cfg.end - cfg.start)
