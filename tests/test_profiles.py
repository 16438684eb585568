"""The profiles as tables of overrides: what each sets, and that it only shrinks."""

from __future__ import annotations

import pytest

from practicecli.specs.config import ENVS, METHODS, flatten
from practicecli.specs.paper import paper_spec
from practicecli.specs.profiles import PROFILE_TABLES, Rule, resolve, sources


def test_quick_compresses_a_per_episode_epsilon_and_leaves_a_per_step_one():
    literal = resolve("maze8", "base", "quick", reading="literal")
    assert literal.dqn.epsilon.decay == pytest.approx(0.99**3)  # 0.970299: 100 episodes
    assert sources("maze8", "base", "quick", reading="literal")["dqn.epsilon.decay"] == (
        "profile quick"
    )
    per_step = resolve("maze8", "base", "quick", reading="eps-per-step")
    assert per_step.dqn.epsilon.decay == 0.99  # the rule's condition fails: left as it is
    assert (literal.schedule.rl_budget, literal.env.max_episode_steps) == (100, 150)


def test_quick_atari_divides_the_epsilon_horizon_and_smoke_sets_each_mazes_own():
    assert resolve("pong", "base", "quick").dqn.epsilon.decay_steps == 50_000  # 1e6 // 20
    assert resolve("pong", "one-step", "quick").dqn.epsilon.decay_steps == 12_500  # 250k
    m8, m16 = resolve("maze8", "one-step", "smoke"), resolve("maze16", "one-step", "smoke")
    assert (m8.env.max_episode_steps, m8.practice.initial_steps) == (20, 4)
    assert (m16.env.max_episode_steps, m16.practice.iteration_steps) == (10, 1)
    assert m8.practice.memory_size == m16.practice.memory_size == 200  # the maze's rows
    assert resolve("maze8", "base", "paper", reading="literal") == paper_spec("maze8", "base")


def test_every_row_is_a_key_that_set_takes_and_every_number_shrinks():
    for profile in PROFILE_TABLES.values():
        for env in ENVS:
            for method in METHODS:
                paper = flatten(paper_spec(env, method))
                spec = flatten(resolve(env, method, profile.name, reading="literal"))
                kind = "maze" if env.startswith("maze") else "atari"
                for key, _ in profile.rows_for(env, kind):
                    assert key in paper, (profile.name, key)
                    if isinstance(paper[key], int | float) and not isinstance(paper[key], bool):
                        assert spec[key] <= paper[key], (profile.name, env, method, key)


def test_a_rule_says_what_it_does():
    r = Rule(power=3, when=(("dqn.epsilon.clock", "episode"),))
    assert r.describe() == "the paper's value ** 3 where dqn.epsilon.clock=episode"
    assert Rule(divide=20).describe() == "the paper's value / 20"
    flat = flatten(paper_spec("pong", "base"))
    assert Rule(divide=4).of(10, flat) == 2 and Rule(divide=4).of(10.0, flat) == 2.5
    assert r.of(0.5, flat) == 0.125  # pong's ε clock is "episode": the rule applies
    assert r.of(0.5, {**flat, "dqn.epsilon.clock": "step"}) == 0.5  # elsewhere it does not


def test_smaller_profiles_keep_the_networks_and_learning_rates():
    paper, quick = (
        flatten(resolve("maze8", "one-step", "paper")),
        flatten(resolve("maze8", "one-step", "quick")),
    )
    for key in ("dqn.lr", "practice.lr", "dqn.batch_size", "dqn.gamma", "dqn.replay_capacity"):
        assert paper[key] == quick[key]
    assert quick["schedule.rl_budget"] < paper["schedule.rl_budget"]
