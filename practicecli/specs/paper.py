"""The thesis's numbers for every environment and method: Table 5.1 (the maze, the
defaults of ``config``), Table 5.2 and Sections 5.3-5.5 (Atari). The ``paper`` profile is
exactly this spec; readings and the smaller profiles start from it."""

from __future__ import annotations

from practicecli.errors import UsageError
from practicecli.specs import variants
from practicecli.specs.config import (
    ENVS,
    MAZE_ENVS,
    METHODS,
    DQNConfig,
    EnvConfig,
    EpsilonConfig,
    EvalConfig,
    PracticeConfig,
    RunSpec,
    ScheduleConfig,
)


def paper_spec(env: str, method: str) -> RunSpec:
    """The thesis's numbers for one environment and method (docs/methods.md's table)."""
    if env not in ENVS:
        raise UsageError(f"unknown environment {env!r} (valid: {', '.join(ENVS)})")
    if method not in METHODS:
        valid = ", ".join((*METHODS, *variants.VARIANTS))
        raise UsageError(f"unknown method {method!r} (valid: {valid})")
    if env in MAZE_ENVS:
        return RunSpec(env=EnvConfig(id=env), method=method)
    # Atari: Table 5.2 and Sections 5.3-5.5.
    eps_steps = 1_000_000 if method == "base" else 250_000
    return RunSpec(
        env=EnvConfig(id=env, max_episode_steps=27_000),
        method=method,
        dqn=DQNConfig(
            batch_size=64,
            replay_capacity=1_000_000,
            gamma=0.99,
            lr=1e-4,
            target_update_env_steps=10_000,
            learning_starts=10_000,
            train_every=4,
            epsilon=EpsilonConfig(kind="linear", start=1.0, end=0.1, decay_steps=eps_steps),
        ),
        practice=PracticeConfig(
            batch_size=64,
            lr=1e-3,
            memory_size=100_000,
            initial_steps=1_000_000,
            iteration_steps=100,
        ),
        schedule=ScheduleConfig(
            rl_budget=2_000_000,
            budget_unit="env_steps",
            n_iter=40,
            iteration_rl=500_000,
            shared_initial_rl=500_000,
            shared_initial_practice=250_000,
            iteration_frozen=(),
        ),
        # The final evaluation: Nature DQN's protocol (Mnih et al. 2015, Methods,
        # "Evaluation procedure"): 30 games at ε = 0.05, each at most 5 minutes of play
        # (18,000 frames = 4,500 agent steps), from the 1-30 no-op starts of the wrappers.
        eval=EvalConfig(final_episodes=30, final_epsilon=0.05, final_max_steps=4_500),
        checkpoint_interval_s=1_800.0,  # an Atari checkpoint holds the 7 GB replay
        log_interval=1_000,
    )
