"""Atari: the DeepMind wrapper chain on the real ale-py games, practice on stacks,
the Table 5.2 schedules, and a smoke run of every Atari figure through the CLI."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from practicecli.envs.atari import make_atari
from practicecli.run.engine import Engine
from practicecli.specs.methods import Collect, Practice, Train, Transfer, build_schedule
from practicecli.specs.profiles import resolve
from practicecli.thesis import experiments, report


@pytest.mark.parametrize(("game", "actions"), [("pong", 6), ("breakout", 4), ("freeway", 3)])
def test_chain_shapes_and_minimal_action_sets(game, actions):
    env = make_atari(game)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, 84, 84) and obs.dtype == np.uint8
    assert env.observation_space.shape == (4, 84, 84)
    assert env.action_space.n == actions
    # after a reset the stack is the first frame, four times
    assert all(np.array_equal(obs[i], obs[0]) for i in range(4))
    obs2, *_ = env.step(0)
    assert np.array_equal(obs2[:3], obs[1:])  # the stack shifts by one frame per step


def _noops(game, seed):
    env = make_atari(game)
    _, info = env.reset(seed=seed)
    return info["episode_frame_number"]


def test_noop_starts_are_seeded_and_fire_is_pressed_on_reset():
    # Freeway has no FIRE: only 1..30 no-op frames before the first observation
    frames = [_noops("freeway", s) for s in range(6)]
    assert all(1 <= f <= 30 for f in frames)
    assert len(set(frames)) > 1  # the number of no-ops is drawn
    assert frames == [_noops("freeway", s) for s in range(6)]  # and seeded
    # Breakout needs FIRE: after the no-ops, FIRE and action 2, 4 frames each
    for s in range(4):
        f = _noops("breakout", s)
        assert 1 + 8 <= f <= 30 + 8


def test_life_loss_is_terminal_for_the_learner_only_and_scores_are_raw():
    env = make_atari("breakout")
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    life_losses, clipped, raw = 0, 0.0, 0.0
    for _ in range(5000):
        _obs, r, term, _trunc, info = env.step(int(rng.integers(4)))
        assert r == np.sign(info["raw_reward"])  # the learner sees clipped rewards
        clipped += r
        raw += info["raw_reward"]
        if info["life_lost"]:
            life_losses += 1
            assert term and not info["game_over"]  # terminal for the learner only
            assert info["lives"] == 5 - life_losses
        if info["game_over"]:
            assert term and info["lives"] == 0
            break
    assert life_losses == 4  # five lives, four lost before the game is over
    assert raw >= clipped >= 0
    # the sign clip of the chain maps Breakout's 4- and 7-point bricks to 1
    wrapper = env
    while not isinstance(wrapper, __import__("gymnasium").wrappers.TransformReward):
        wrapper = wrapper.env
    assert [wrapper.func(x) for x in (7.0, 4.0, 1.0, 0.0, -1.0)] == [1, 1, 1, 0, -1]


def test_pong_has_no_lives_to_lose():
    env = make_atari("pong")
    env.reset(seed=0)
    for _ in range(300):
        _, _, term, _, info = env.step(1)
        assert not info["life_lost"] and not term


def test_iterative_and_shared_schedules_with_table_5_2():
    it = build_schedule(resolve("breakout", "iterative", "paper"))
    assert list(it[:3]) == [
        Collect(100_000),
        Practice(1_000_000, "practice_memory"),
        Transfer("practice", "q", ("conv1", "conv2", "conv3")),
    ]
    trains = [p for p in it if isinstance(p, Train)]
    assert trains == [Train(500_000, "env_steps")] * 4  # 2M RL steps; N_iter=40 is a cap
    assert [p for p in it if isinstance(p, Practice)][1:] == [Practice(100, "practice_memory")] * 3
    assert not any(type(p).__name__ == "Freeze" for p in it)  # nothing frozen on Atari
    assert Transfer("q", "practice", ("fc",)) in it

    sh = build_schedule(resolve("freeway", "shared", "paper"))
    assert not any(isinstance(p, Collect) for p in sh)  # no practice collection
    assert sh[0] == Train(500_000, "env_steps")
    assert sh[2] == Practice(250_000, "replay")  # delayed practice on the RL replay
    assert sum(p.amount for p in sh if isinstance(p, Train)) == 2_000_000

    base = resolve("pong", "base", "paper")
    assert base.dqn.epsilon.decay_steps == 1_000_000
    assert resolve("pong", "one-step", "paper").dqn.epsilon.decay_steps == 250_000
    assert (base.dqn.batch_size, base.dqn.replay_capacity, base.dqn.train_every) == (
        64,
        1_000_000,
        4,
    )


@pytest.mark.parametrize("target", ["stack", "last_frame"])
def test_practice_target_on_stacks(tmp_path, target):
    spec = resolve("breakout", "one-step", "smoke", {"practice.target": target})
    eng = Engine(spec, 0, tmp_path / "run", torch.device("cpu"))
    assert eng.learner.practice_net is not None and eng.learner.practice_memory is not None
    channels = 4 if target == "stack" else 1
    assert eng.learner.practice_net.practice_head.state_shape == (channels, 84, 84)
    eng._collect(Collect(120))
    batch = eng.learner.practice_memory.sample(8, np.random.default_rng(0))
    x = torch.from_numpy(batch.obs).float() / 255
    delta = (batch.next_obs.astype(np.float32) - batch.obs.astype(np.float32)) / 255
    delta = torch.from_numpy(delta[:, -channels:])
    with torch.no_grad():
        full = eng.learner.practice_net(x)[torch.arange(8), torch.from_numpy(batch.actions)]
        expected = ((full - delta) ** 2).mean()
        got = eng.learner.practice_loss(batch)
    assert torch.allclose(got, expected, rtol=1e-5, atol=1e-7)


@pytest.mark.slow
def test_everything_from_smoke_runs(cli, tmp_path, copy_smoke_runs):
    """`run all` (2 seeds, smoke) on a store that already holds five of its maze8 runs,
    then `aggregate all`, `plot all` and `report`: the finished runs are kept as they
    are, and every figure and table, the aggregate files, and seven verdicts come out."""
    res = str(tmp_path / "r")
    held = copy_smoke_runs(tmp_path / "r", ("base", "one-step", "iterative"), (0, 1)).runs
    before = {d.name: (d / "episodes.parquet").read_bytes() for d in held.iterdir()}
    assert len(before) == 5  # base and one-step seeds 0-1, iterative seed 0
    run = ["run", "all", "--seeds", "2", "--profile", "smoke", "--device", "cpu"]
    r = cli(*run, "--results-dir", res, "--workers", 2)  # both cores: 1 thread per run
    assert r.exit_code == 0, r.output
    for name, data in before.items():  # skipped, not run again
        assert (tmp_path / "r" / "runs" / name / "episodes.parquet").read_bytes() == data
    every = pd.read_parquet(tmp_path / "r" / "runs")
    # every Atari run ends with its final evaluation: 2 whole games at smoke, after the
    # schedule (the training rows below are the runs' own)
    finals = every[(every["kind"] == "eval") & every["env"].isin(["pong", "breakout", "freeway"])]
    assert (finals.groupby(["env", "method", "seed"]).size() == 2).all()
    df = every[every["kind"] == "train"]
    atari = ["fig5.6", "fig5.7", "fig5.8", "fig5.9", "fig5.11", "fig5.12", "fig5.13"]
    want = {(e, m) for f in atari for e, m in experiments.get_figure(f).run_keys()}
    assert want <= set(zip(df["env"], df["method"], strict=True))
    assert set(df["seed"]) == {0, 1}
    last = df[df["env"].isin(["pong", "breakout", "freeway"])]
    last = last.sort_values("episode").groupby(["env", "method", "seed"]).last()
    for (env, method, _seed), row in last.iterrows():
        spec = resolve(env, method, "smoke")
        if spec.method in ("one-step", "iterative"):  # practice collection (variants too)
            assert row["env_interactions"] == row["env_step"] + spec.practice.memory_size
        else:  # base, and shared: practice from the RL replay, no extra interactions
            assert row["env_interactions"] == row["env_step"]
    # whole games: every row's length is RL steps of one game, summing to the steps
    for _key, d in df.groupby(["env", "method", "seed"]):
        d = d.sort_values("episode")
        assert d["env_step"].iloc[-1] == d["length"].sum()

    r = cli("aggregate", "all", "--results-dir", res)
    assert r.exit_code == 0, r.output
    curves = [f.id for f in experiments.FIGURES.values() if f.kind in ("reward", "epsilon")]
    train = df[df["kind"] == "train"]
    for fid in curves:
        agg = pd.read_parquet(tmp_path / "r" / "aggregate" / f"{fid}.parquet")
        for spec in experiments.get_figure(fid).specs("smoke"):
            a = agg[(agg["env"] == spec.env.id) & (agg["method"] == spec.arm)]
            rows = train[train["config_hash"] == spec.config_hash]
            assert len(a) and len(rows), (fid, spec.env.id, spec.method)
            # a seed counts at x from its first logged point (the end of its first
            # episode or game) to its last: by hand from the episode rows
            by_episode = (a["x_unit"] == "episodes").all()
            col = "episode" if by_episode else "env_step"
            first, last = rows.groupby("seed")[col].min(), rows.groupby("seed")[col].max()
            xs = a["x"].to_numpy() - (1 if by_episode else 0)  # episode x is 1-based
            want = [int(((first <= x) & (x <= last)).sum()) for x in xs]
            assert a["n_seeds"].tolist() == want, (fid, spec.env.id, spec.method)
        both = agg[agg["n_seeds"] == 2]
        assert len(both) and (both["ci_low"] <= both["ci_high"] + 1e-9).all()

    figs = tmp_path / "f"
    r = cli("plot", "all", "--results-dir", res, "--figures-dir", str(figs))
    assert r.exit_code == 0, r.output
    for fid in experiments.FIGURES:
        assert (figs / f"{fid}.png").stat().st_size > 5_000, fid
    assert (figs / "table5.2.md").exists() and (figs / "fig6.2.md").exists()
    # the Atari activations figure names its budget, as the reward panels do (smoke: 400)
    assert (
        "(profile smoke, 400 agent steps, 2 one-step seeds)"
        in (figs / "fig6.2.md").read_text().splitlines()[0]
    )

    r = cli("report", "--results-dir", res)
    assert r.exit_code == 0, r.output
    assert r.output.count("**Verdict:") == 7
    claims = r.output.split("## The attribution arm")[0]  # the project's arms: paper, quick
    assert report.BY_READING_WORDS in claims  # the table by reading, whose legend names
    claims = claims.replace(report.BY_READING_WORDS, "")  # the words: no claim lacks runs
    assert "runs missing" not in claims
    assert "share of live conv-3 filters with correlation" in r.output  # claim 7, both games
    assert "breakout interactions: shared mean" in r.output  # claim 6's third comparison
    assert r.output.count("Rule: ") == 7


def test_plateau_early_stopping_rule(tmp_path):
    spec = resolve(
        "breakout",
        "base",
        "smoke",
        {"schedule.early_stop": "plateau", "schedule.early_stop_patience": "1000"},
    )
    eng = Engine(spec, 0, tmp_path / "run", torch.device("cpu"))
    c = eng.counters

    def game(ret, steps=100):
        c.env_step += steps
        eng.records.rows.append({"return": ret})
        return eng._should_stop_early()

    assert not any(game(0.0) for _ in range(99))  # fewer than 100 games: never
    assert not game(1.0)  # first full window: mean 0.01 is the best so far
    assert (c.best_mean, c.best_mean_step) == (0.01, 10_000)
    # rising by less than min_delta (0.5) is no progress; 1,000 steps later it stops
    assert not any(game(1.0) for _ in range(9))
    assert game(1.0)
    assert c.env_step - c.best_mean_step == 1_000
    off = Engine(resolve("breakout", "base", "smoke"), 0, tmp_path / "off", torch.device("cpu"))
    off.records.rows = [{"return": 0.0}] * 200
    off.counters.env_step = 10**6
    assert not off._should_stop_early()  # the default: equal budgets, no early stop
