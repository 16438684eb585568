"""The paper profile is the thesis: Tables 5.1 and 5.2 as specs."""

from __future__ import annotations

from practicecli.specs.config import flatten
from practicecli.specs.profiles import resolve


def test_paper_profile_is_the_thesis():
    s = resolve("maze8", "iterative", "paper")
    f = flatten(s)
    assert f["dqn.batch_size"] == 50 and f["dqn.replay_capacity"] == 1000
    assert f["dqn.gamma"] == 0.9 and f["dqn.lr"] == 1e-3 and f["practice.lr"] == 1e-4
    assert f["dqn.target_update_env_steps"] == 1 and f["dqn.epsilon.decay"] == 0.99
    assert f["schedule.rl_budget"] == 300 and f["env.max_episode_steps"] == 500
    assert f["practice.initial_steps"] == 10_000 and f["practice.iteration_steps"] == 1_000
    assert f["schedule.n_iter"] == 20 and f["schedule.iteration_rl"] == 20
    a = flatten(resolve("breakout", "base", "paper"))
    assert a["dqn.batch_size"] == 64 and a["dqn.replay_capacity"] == 1_000_000
    assert a["dqn.gamma"] == 0.99 and a["dqn.lr"] == 1e-4 and a["practice.lr"] == 1e-3
    assert a["dqn.target_update_env_steps"] == 10_000 and a["dqn.train_every"] == 4
    assert a["dqn.epsilon.decay_steps"] == 1_000_000
    assert flatten(resolve("breakout", "one-step", "paper"))["dqn.epsilon.decay_steps"] == 250_000
