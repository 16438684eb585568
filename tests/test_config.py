from __future__ import annotations

import pytest

from practicecli.errors import UsageError
from practicecli.specs.config import config_hash, flatten, from_dict, to_dict
from practicecli.specs.overrides import apply_overrides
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


def test_smaller_profiles_keep_the_networks_and_learning_rates():
    paper, quick = (
        flatten(resolve("maze8", "one-step", "paper")),
        flatten(resolve("maze8", "one-step", "quick")),
    )
    for key in ("dqn.lr", "practice.lr", "dqn.batch_size", "dqn.gamma", "dqn.replay_capacity"):
        assert paper[key] == quick[key]
    assert quick["schedule.rl_budget"] < paper["schedule.rl_budget"]


def test_hash_is_content_and_ignores_the_profile_label():
    a = resolve("maze8", "base", "paper")
    assert config_hash(a) == config_hash(resolve("maze8", "base", "paper"))
    assert config_hash(a) != config_hash(apply_overrides(a, {"dqn.lr": "0.002"}))
    assert config_hash(a) != config_hash(resolve("maze8", "one-step", "paper"))
    import dataclasses

    assert config_hash(dataclasses.replace(a, profile="other")) == config_hash(a)


def test_overrides_are_typed():
    s = apply_overrides(
        resolve("maze8", "iterative", "paper", None, "literal"),  # a per-episode ε
        {
            "dqn.batch_size": "32",
            "dqn.epsilon.kind": "linear",
            "env.layout_seed": "7",
            "schedule.iteration_frozen": "conv1,conv2",
            "env.map_file": "none",
        },
    )
    assert s.dqn.batch_size == 32 and s.dqn.epsilon.kind == "linear"
    assert s.env.layout_seed == 7 and s.schedule.iteration_frozen == ("conv1", "conv2")
    assert s.env.map_file is None


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("dqn.batch_size", "1.5", "expected an integer"),
        ("dqn.lr", "fast", "expected a number"),
        ("dqn.gamma", "1.5", "dqn.gamma=1.5"),
        ("schedule.initial_transfer", "conv9", "unknown layer 'conv9'"),
        ("method", "base", "fixed by the figure"),
        ("nope", "1", "unknown key"),
    ],
)
def test_bad_overrides(key, value, needle):
    with pytest.raises(UsageError, match=needle):
        apply_overrides(resolve("maze8", "base", "paper"), {key: value})


def test_spec_roundtrips_through_its_manifest_dict():
    s = resolve("maze16", "shared", "quick")
    assert from_dict(to_dict(s)) == s


def test_figures_share_runs():
    from practicecli.thesis.experiments import get_figure

    a = {s.config_hash for s in get_figure("fig5.5").specs("quick")}
    b = {s.config_hash for s in get_figure("fig5.10").specs("quick")}
    assert len(a) == 2 and a < b and len(b) == 6


def test_the_decision_rule_picks_the_feasible_reading_where_base_learns_most():
    from practicecli.specs.readings import choose_default

    feasible = {"literal": False, "eps-per-step": True, "careful": True}
    # More base seeds learn under careful: it wins although it is further from the text.
    assert choose_default(feasible, {"literal": 8, "eps-per-step": 3, "careful": 5}) == "careful"
    assert choose_default(feasible, {"eps-per-step": 6, "careful": 5}) == "eps-per-step"
    # A tie goes to the reading with fewer overrides (eps-per-step: 2, careful: 6).
    assert choose_default(feasible, {"eps-per-step": 4, "careful": 4}) == "eps-per-step"
    # An infeasible reading never wins, however well base learns under it.
    assert choose_default({"literal": False}, {"literal": 8}) == "literal"  # none feasible
    assert choose_default({"literal": False, "careful": True}, {"literal": 8, "careful": 0}) == (
        "careful"
    )
    with pytest.raises(ValueError, match="careful"):
        choose_default(feasible, {"eps-per-step": 1})
