"""Readings of the open settings (issue 15): fields, named readings, ε clocks, target sync
by episodes, RMSprop, late freezing, greedy evaluation, the oracle, export/import."""

from __future__ import annotations

import dataclasses
import itertools
import re

import numpy as np
import pandas as pd
import pytest
import torch

from practicecli.agent.networks import layer_parameters
from practicecli.agent.schedules import epsilon, epsilon_array
from practicecli.errors import UsageError
from practicecli.run.engine import Engine
from practicecli.specs import readings
from practicecli.specs.config import EpsilonConfig, config_hash, flatten, format_value
from practicecli.specs.methods import Freeze, Train, build_schedule
from practicecli.specs.profiles import resolve
from practicecli.thesis.oracle import first_threshold_episode, oracle_for

CPU = torch.device("cpu")


def smoke(method, reading="literal", **overrides):
    return resolve("maze8", method, "smoke", {k: str(v) for k, v in overrides.items()}, reading)


# -- fields and hashes ---------------------------------------------------------------------


def test_new_fields_at_their_defaults_keep_the_hashes_runs_had_before_them():
    # Hashes printed by `practice show` at commit 138b93b, before any field of the
    # readings existed (literal is today's behaviour).
    before = {
        ("maze8", "base", "paper"): "9cf236b515aa",
        ("maze8", "iterative", "quick"): "180f9177ca36",
        ("maze16", "shared", "paper"): "149265f4cd6d",
        ("breakout", "one-step", "paper"): "65d16fbe6eb9",
        ("freeway", "shared", "quick"): "c02d55e4ded3",
    }
    # Atari runs gained the final evaluation later (issue 37, before any Atari run was
    # banked): with it off, their identity is what it was.
    no_final = {"eval.final_episodes": "0", "eval.final_epsilon": "0", "eval.final_max_steps": "0"}
    for (env, method, profile), want in before.items():
        off = no_final if env in ("pong", "breakout", "freeway") else None
        assert resolve(env, method, profile, off, "literal").config_hash == want
    assert resolve("breakout", "one-step", "paper", None, "literal").config_hash != "65d16fbe6eb9"
    # smoke's 8x8 move cap was 40 then (20 since): at 40, the same identity
    old_smoke = resolve("maze8", "base", "smoke", {"env.max_episode_steps": "40"}, "literal")
    assert old_smoke.config_hash == "ce61b8c8b5d4"
    spec = resolve("maze8", "base", "paper", None, "literal")
    # Away from its default, a new field is part of the identity; the label is not.
    assert config_hash(dataclasses.replace(spec, reading="other")) == "9cf236b515aa"
    moved = resolve("maze8", "base", "paper", {"dqn.rmsprop_centered": "true"}, "literal")
    assert moved.config_hash != "9cf236b515aa"


def test_show_keys_differ_only_where_the_reading_says(cli):
    lit = cli("show", "fig5.5", "--reading", "literal")
    car = cli("show", "fig5.5", "--reading", "careful")
    assert lit.exit_code == 0 and car.exit_code == 0

    def keys(text):
        return dict(
            line.split(" = ", 1) for line in text.splitlines() if " = " in line and "#" not in line
        )

    a, b = keys(lit.output), keys(car.output)
    changed = {k for k in a if a[k] != b[k]}
    assert changed == {
        "dqn.epsilon.clock",
        "dqn.epsilon.end",
        "dqn.target_update_unit",
        "dqn.rmsprop_alpha",
        "dqn.rmsprop_eps",
        "reading",
    }
    # every field of the spec is printed (derived from the spec, not a list kept by hand)
    assert set(a) == set(flatten(resolve("maze8", "base", "paper")))


def test_every_named_reading_resolves_and_labels_its_runs():
    for name, r in readings.READINGS.items():
        spec = resolve("maze8", "one-step", "paper", None, name)
        assert spec.reading == name
        flat = flatten(spec)
        for key, value in r.overrides:
            assert format_value(flat[key]) == value
        # Atari follows Table 5.2 under any reading, labelled literal.
        atari = resolve("breakout", "one-step", "paper", None, name)
        assert atari.reading == "literal"
        assert (
            atari.config_hash
            == resolve("breakout", "one-step", "paper", None, "literal").config_hash
        )


def test_runs_made_with_set_are_custom_unless_they_equal_a_named_reading():
    assert resolve("maze8", "base", "paper", {"dqn.lr": "0.002"}, "literal").reading == "custom"
    same = {"dqn.epsilon.clock": "step", "dqn.epsilon.end": "0.01"}
    assert resolve("maze8", "base", "paper", same, "literal").reading == "eps-per-step"
    # --set of a field outside the hash keeps the reading's name
    assert resolve("maze8", "base", "paper", {"compile": "on"}, "careful").reading == "careful"
    with pytest.raises(UsageError, match="--reading"):
        resolve("maze8", "base", "paper", {"reading": "careful"})


def test_a_reading_file_is_validated_like_set(tmp_path):
    good = tmp_path / "mine.toml"
    good.write_text(
        'name = "slow-eps"\nwhy = "a test"\n[overrides]\n"dqn.epsilon.decay" = 0.995\n'
        '"dqn.epsilon.end" = 0.05\n'
    )
    spec = resolve("maze8", "base", "paper", None, str(good))
    assert spec.reading == "slow-eps" and spec.dqn.epsilon.decay == 0.995
    assert spec.dqn.epsilon.end == 0.05
    cases = {
        'name = "x"\n[overrides]\n"dqn.nope" = 1\n': "unknown key",
        'name = "x"\n[overrides]\n"dqn.gamma" = 2\n': "dqn.gamma=2",
        'name = "literal"\n[overrides]\n"dqn.gamma" = 0.5\n': "built-in reading",
        '[overrides]\n"dqn.gamma" = 0.5\n': "needs name",
        'name = "x"\n': "needs an [overrides] table",
        'name = "x"\ncolour = 1\n[overrides]\n"dqn.gamma" = 0.5\n': "unknown key 'colour'",
        "name = \n": "not valid TOML",
    }
    for i, (text, needle) in enumerate(cases.items()):
        bad = tmp_path / f"bad{i}.toml"
        bad.write_text(text)
        with pytest.raises(UsageError, match=re.escape(needle)) as info:
            readings.get(str(bad))
        assert str(bad) in str(info.value)
    with pytest.raises(UsageError, match="valid: literal, eps-per-step"):
        readings.get("nonsense")


def test_readings_command_lists_every_reading(cli):
    res = cli("readings")
    assert res.exit_code == 0
    for name, r in readings.READINGS.items():
        assert name in res.output
        for key, _ in r.overrides:
            assert key in res.output


# -- ε clocks ------------------------------------------------------------------------------


def test_epsilon_per_episode_and_per_step_tables():
    per_episode = EpsilonConfig(decay=0.99)
    # ε = 0.99^episode: the step count does not matter
    assert [epsilon(per_episode, k, 1000 * k) for k in range(4)] == pytest.approx(
        [1.0, 0.99, 0.9801, 0.970299]
    )
    per_step = EpsilonConfig(decay=0.99, clock="step", end=0.01)
    assert [epsilon(per_step, 0, n) for n in (0, 1, 2, 100)] == pytest.approx(
        [1.0, 0.99, 0.9801, 0.36603234]
    )
    # 0.99^459 = 0.00995 < 0.01: the floor holds from step 459 on
    assert epsilon(per_step, 0, 458) == pytest.approx(0.99**458)
    assert epsilon(per_step, 0, 459) == 0.01 and epsilon(per_step, 7, 10_000) == 0.01
    lin = EpsilonConfig(kind="linear", start=1.0, end=0.1, decay_steps=100)
    for cfg in (per_episode, per_step, lin):
        steps = np.array([0, 1, 50, 100, 500])
        assert epsilon_array(cfg, 3, steps) == pytest.approx([epsilon(cfg, 3, n) for n in steps])


# -- target sync, RMSprop, freezing ----------------------------------------------------------


def test_target_synced_by_episodes_changes_exactly_at_episode_ends(tmp_path):
    spec = smoke("base", "target-per-episode", **{"dqn.target_update_episodes": 2})
    eng = Engine(spec, 0, tmp_path / "run", CPU)
    assert eng.learner.target_net is not eng.learner.q_net
    w = eng.learner.target_net.q_head.weight
    synced = [w.detach().clone()]
    syncs = []
    real_sync, real_step = eng._sync_target, eng.env.step

    def sync():
        real_sync()
        syncs.append((eng.counters.episode, eng.counters.env_step))
        synced.append(w.detach().clone())

    def step(action):
        # between two syncs the target never moves, while the online network learns
        assert torch.equal(w, synced[-1])
        return real_step(action)

    eng._sync_target = sync  # type: ignore[method-assign]
    eng.env.step = step  # type: ignore[method-assign]
    eng.run()
    # Period 2 episodes, smoke episodes of 20 moves: after episodes 2, 4 and 6.
    assert syncs == [(2, 40), (4, 80), (6, 120)]
    # updates begin at env step 50: the first sync copies the untrained network, then
    # the online network learns between every two syncs
    assert torch.equal(synced[0], synced[1])
    assert all(not torch.equal(a, b) for a, b in itertools.pairwise(synced[1:]))
    assert torch.equal(w, eng.learner.q_net.q_head.weight)  # synced at the last episode's end


def test_rmsprop_decay_and_centred_reach_the_optimizer(tmp_path):
    spec = smoke("base", "keras-rmsprop", **{"dqn.rmsprop_centered": "true"})
    eng = Engine(spec, 0, tmp_path / "run", CPU)
    group = eng.learner.rl_opt.param_groups[0]
    assert group["alpha"] == 0.9 and group["eps"] == 1e-7 and group["centered"] is True
    lit = Engine(smoke("base"), 0, tmp_path / "lit", CPU).learner.rl_opt.param_groups[0]
    assert lit["alpha"] == 0.99 and lit["eps"] == 1e-8 and lit["centered"] is False


def test_late_freezing_lets_the_first_rl_spell_train_the_conv_layers(tmp_path):
    # smoke's RL spells are 2 games of 20 moves, and updates begin at step 50: spells
    # of 3 games, so the first one makes some (steps 50-60)
    spec = smoke("iterative", "freeze-after-first-rl", **{"schedule.iteration_rl": 3})
    phases = build_schedule(spec)
    kinds = [type(p).__name__ for p in phases]
    # collect, practice, transfer, train, FREEZE, transfer, practice, transfer, train
    assert kinds.index("Freeze") == kinds.index("Train") + 1
    assert build_schedule(smoke("iterative"))[3] == Freeze(("conv1", "conv2", "conv3"))
    eng = Engine(spec, 0, tmp_path / "run", CPU)
    conv = layer_parameters(eng.learner.q_net, "conv2")["weight"]
    seen = {}
    real = eng._run_phase

    def watch(i, phase):
        before = conv.detach().clone()
        real(i, phase)
        seen[i] = not torch.equal(before, conv)

    eng._run_phase = watch  # type: ignore[method-assign]
    eng.run()
    trains = [i for i, p in enumerate(phases) if isinstance(p, Train)]
    assert seen[trains[0]] is True  # the first RL spell fine-tunes conv2
    assert all(seen[i] is False for i in trains[1:])  # locked from then on
    assert not conv.requires_grad


def test_freezing_only_the_q_network(tmp_path):
    spec = smoke("iterative", **{"schedule.freeze_networks": "q"})
    assert build_schedule(spec)[3] == Freeze(("conv1", "conv2", "conv3"), ("q",))
    eng = Engine(spec, 0, tmp_path / "run", CPU)
    eng.run()
    assert not layer_parameters(eng.learner.q_net, "conv1")["weight"].requires_grad
    assert eng.learner.practice_net is not None
    assert layer_parameters(eng.learner.practice_net, "conv1")["weight"].requires_grad


# -- rows, greedy evaluation ---------------------------------------------------------------


@pytest.mark.slow
def test_compare_keeps_readings_apart(tmp_path, cli, copy_smoke_runs):
    r = tmp_path / "r"
    copy_smoke_runs(r, ("base", "one-step"))  # seed 0 under the default, eps-per-step
    res = cli("run", "fig5.5", "--profile", "smoke", "--reading", "literal",
              "--results-dir", r, "--device", "cpu")  # fmt: skip
    assert res.exit_code == 0, res.output
    res = cli("compare", "base", "one-step", "--results-dir", r, "--profile", "smoke",
              "--reading", "literal", "--reading", "eps-per-step", "--format", "json")  # fmt: skip
    assert res.exit_code == 0, res.output
    import json

    rows = json.loads(res.output)
    assert [(x["method"], x["reading"]) for x in rows] == [
        ("base", "literal"),
        ("one-step", "literal"),
        ("base", "eps-per-step"),
        ("one-step", "eps-per-step"),
    ]
    assert all(x["seeds"] == 1 for x in rows)  # one run each: nothing averaged across readings
    df = pd.read_parquet(r / "runs")
    for x in rows:
        mine = df[(df["method"] == x["method"]) & (df["reading"] == x["reading"])]
        assert x["auc_mean_return"] == pytest.approx(mine["return"].mean())
    # P(> base) within each reading: base against itself is exactly 0.5
    assert rows[0]["p_improvement_vs_first"] == 0.5 and rows[2]["p_improvement_vs_first"] == 0.5
    one = cli("compare", "base", "one-step", "--results-dir", r, "--profile", "smoke",
              "--reading", "careful")  # fmt: skip
    assert one.exit_code == 1 and "no finished runs" in one.output and "careful" in one.output


# -- the oracle ----------------------------------------------------------------------------


def tiny_spec(tmp_path, cap, **overrides):
    # S beside G, walls below: right wins (+30); left, up and down bump (-5, stay).
    path = tmp_path / "tiny.txt"
    path.write_text("SG\n##\n")
    sets = {"env.map_file": str(path), "env.max_episode_steps": str(cap)}
    sets |= {"schedule.rl_budget": "3", **{k: str(v) for k, v in overrides.items()}}
    return resolve("maze8", "base", "paper", sets, "literal")


def test_oracle_on_a_tiny_map_matches_hand_computed_returns(tmp_path):
    # ε = 1 throughout (decay 1): each move hits the goal with p = 1/4.
    # Cap 2: E = 1/4 * 30 + 3/4 * 1/4 * (30 - 5) + (3/4)^2 * (-10) = 7.5 + 4.6875 - 5.625
    spec = tiny_spec(tmp_path, 2, **{"dqn.epsilon.decay": 1.0})
    o = oracle_for(spec, replicates=200_000)
    assert o.expected_return == pytest.approx([6.5625] * 3, abs=0.1)
    # ε = 0: the optimal move every time, +30.
    greedy = oracle_for(tiny_spec(tmp_path, 2, **{"dqn.epsilon.start": 0.0}), replicates=100)
    assert greedy.expected_return.tolist() == [30.0, 30.0, 30.0]
    # Per-step clock, decay 0.5, cap 2, episode 1: ε = 1 at the first move, 0.5 at the
    # second (p = 1 - 0.5 * 3/4 = 0.625): 7.5 + 3/4 * 0.625 * 25 + 3/4 * 0.375 * (-10)
    step = tiny_spec(tmp_path, 2, **{"dqn.epsilon.clock": "step", "dqn.epsilon.decay": 0.5})
    first = oracle_for(step, replicates=200_000).expected_return[0]
    assert first == pytest.approx(7.5 + 11.71875 - 2.8125, abs=0.1)
    # The same schedule per episode is ε = 1 for all of episode 1: 6.5625.
    ep = tiny_spec(tmp_path, 2, **{"dqn.epsilon.decay": 0.5})
    assert oracle_for(ep, replicates=200_000).expected_return[0] == pytest.approx(6.5625, abs=0.1)


def test_oracle_threshold_episode_counts_full_windows():
    assert first_threshold_episode(np.full(30, 5.0), 0.0) == 10  # the first full window
    ramp = np.array([-10.0] * 10 + [10.0] * 20)
    assert first_threshold_episode(ramp, 0.0) == 15  # 5 x -10 + 5 x 10 = 0 at episode 15
    assert first_threshold_episode(np.full(30, -1.0), 0.0) is None


def test_oracle_command_json(cli):
    import json

    res = cli("oracle", "fig5.10", "--profile", "smoke", "--reading", "careful",
              "--format", "json", "--replicates", "200")  # fmt: skip
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert set(data) == {"maze8", "maze16"}
    assert data["maze8"]["cap"] == 20 and data["maze16"]["cap"] == 10  # smoke's move caps
    for d in data.values():
        assert d["reading"] == "careful" and len(d["expected_return"]) == 6
        assert d["first_threshold_episode"] is None  # 6 episodes: no full 10-episode window
        assert d["first_passage_episode"] == {"median": None, "low": None, "high": None}
    bad = cli("oracle", "fig5.7")
    assert bad.exit_code == 2 and "not a maze figure" in bad.output


def test_oracle_command_table_has_one_column_per_maze(cli):
    res = cli("oracle", "fig5.10", "--profile", "smoke", "--reading", "careful",
              "--replicates", "200")  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = {}
    for line in res.output.splitlines():
        cells = [c.strip() for c in line.strip("│ ").split("│")]
        if len(cells) == 3:
            rows[cells[0]] = cells[1:]
    assert rows["shortest path (moves)"] == ["14", "22"]  # the two mazes of Fig. 5.1
    assert rows["best return"] == ["17", "9"]  # 31 - 14 moves, 31 - 22 moves
    assert rows["move cap"] == ["20", "10"]  # smoke's caps
    assert rows["expected curve at threshold"] == ["never", "never"]  # 6 episodes
    assert rows["one run at threshold, median [95%]"] == ["never", "never"]
    assert rows["E[return], episode 10"] == ["-", "-"]
    assert float(rows["E[return], episode 1"][0]) < 0  # ε = 1 in episode 1: a random walk


# -- export and import ---------------------------------------------------------------------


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
