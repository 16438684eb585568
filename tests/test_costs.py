"""Cost estimates count the steps of the phase schedule (what the engine will run) and
take their rates from a data file that `practice bench --save-rates` writes."""

from __future__ import annotations

import json

import pytest

from practicecli.run import costs
from practicecli.specs.config import ENVS, METHODS, PROFILES
from practicecli.specs.methods import Collect, Practice, Train, build_schedule
from practicecli.specs.profiles import resolve


def test_step_counts_by_hand():
    # iterative, maze, paper: 15 spells of 20 episodes; a short practice after each but
    # the last (14 x 1,000) plus the initial 10,000; 10,000 random transitions
    it = costs.step_counts(resolve("maze8", "iterative", "paper"))
    assert (it.collect_env_steps, it.practice_grad_steps, it.rl_episodes) == (10_000, 24_000, 300)
    # quick: spells of 7 episodes, 14 of them fit 98 of the 100 (14 short practices of
    # 30), the last 2 episodes are trained without practice after them: 300 + 420
    q = costs.step_counts(resolve("maze8", "iterative", "quick"))
    assert (q.collect_env_steps, q.practice_grad_steps, q.rl_episodes) == (1_000, 720, 100)
    # shared on Atari: 500,000 first, delayed practice 250,000, then 3 spells of
    # 500,000 with 100-step practices after the first two: 250,000 + 2 x 100
    sh = costs.step_counts(resolve("breakout", "shared", "paper"))
    assert (sh.collect_env_steps, sh.practice_grad_steps) == (0, 250_200)
    assert (sh.rl_env_steps, sh.rl_episodes) == (2_000_000, 0)
    base = costs.step_counts(resolve("pong", "base", "paper"))
    assert (base.practice_grad_steps, base.rl_env_steps) == (0, 2_000_000)


@pytest.mark.parametrize("profile", PROFILES)
def test_step_counts_equal_the_schedules_for_every_env_and_method(profile):
    for env in ENVS:
        for method in METHODS:
            spec = resolve(env, method, profile)
            n = costs.step_counts(spec)
            phases = build_schedule(spec)
            assert n.collect_env_steps == sum(
                p.transitions for p in phases if isinstance(p, Collect)
            )
            assert n.practice_grad_steps == sum(
                p.grad_steps for p in phases if isinstance(p, Practice)
            )
            rl = n.rl_episodes if spec.schedule.budget_unit == "episodes" else n.rl_env_steps
            assert rl == spec.schedule.rl_budget  # every method gets the figure's budget
            assert rl == sum(p.amount for p in phases if isinstance(p, Train))


def test_step_counts_equal_what_the_engine_did(smoke_store):
    """The runs the engine made (conftest's smoke store) did what the estimate counts."""
    for method in METHODS:
        spec = resolve("maze8", method, "smoke")
        manifest = smoke_store.run_dir(spec, 0).manifest()
        assert manifest is not None
        c = manifest.counters
        n = costs.step_counts(spec)
        assert c.practice_updates == n.practice_grad_steps, method
        assert c.env_interactions - c.env_step == n.collect_env_steps, method
        assert c.episode == n.rl_episodes, method


def test_rates_come_from_the_file_that_bench_writes(tmp_path, monkeypatch):
    spec = resolve("maze8", "one-step", "paper")
    default = costs.estimate_seconds(spec)
    path = tmp_path / "rates.json"
    machine = {"cpu": "Test CPU", "avx2": True, "cores": 2, "threads": 1, "date": "2026-01-02"}
    costs.save_rate(path, "seconds_per_practice_step", "maze8", 1.0, machine, "a test")
    saved = json.loads(path.read_text())["seconds_per_practice_step"]["maze8"]
    assert saved == {
        "value": 1.0,
        "machine": "Test CPU (avx2), 2 cores, 1 torch threads",
        "date": "2026-01-02",
        "source": "a test",
    }
    monkeypatch.setenv(costs.RATES_ENV, str(path))
    # 10,000 practice steps now cost 10,000 s instead of 10,000 x 0.087
    assert costs.estimate_seconds(spec) == pytest.approx(default + 10_000 * (1.0 - 0.087))


def test_steps_per_episode_follow_the_reading_and_scale_with_the_cap():
    table = {
        "steps_per_episode": {
            "maze8@500": {"value": 100.0},  # literal, paper cap
            "maze8@150@eps-per-step": {"value": 120.0},  # 80% of the quick cap
        }
    }
    spe = costs.steps_per_episode
    assert spe("maze8", 500, table) == 100.0  # literal, measured at this cap
    assert spe("maze8", 150, table) == pytest.approx(30.0)  # literal at 500: 20% of the cap
    assert spe("maze8", 150, table, "eps-per-step") == 120.0
    assert spe("maze8", 500, table, "eps-per-step") == pytest.approx(400.0)  # 80% of 500
    assert spe("maze8", 500, table, "careful") == 100.0  # not measured: literal's figure
    assert spe("maze16", 500, table, "careful") == 500.0  # nothing known: the cap


def test_episode_lengths_are_measured_from_finished_runs_and_saved(
    tmp_path, monkeypatch, copy_smoke_runs
):
    s = copy_smoke_runs(tmp_path / "r", ("base",))  # seed 0 under the default reading
    spec = resolve("maze8", "base", "smoke", None, "eps-per-step")
    rows = s.run_dir(spec, 0).episodes()
    train = rows[rows["kind"] == "train"]
    (got,) = costs.episode_lengths(s)
    assert (got["env"], got["cap"], got["reading"], got["runs"]) == (
        "maze8", spec.env.max_episode_steps, "eps-per-step", 1
    )  # fmt: skip
    assert (got["steps"], got["episodes"]) == (int(train["length"].sum()), len(train))
    assert got["steps_per_episode"] == round(got["steps"] / got["episodes"], 1)
    path = tmp_path / "rates.json"
    costs.save_episode_lengths(path, [got], "a test store")
    monkeypatch.setenv(costs.RATES_ENV, str(path))
    key = f"maze8@{spec.env.max_episode_steps}@eps-per-step"
    assert costs.rates()["steps_per_episode"][key]["value"] == got["steps_per_episode"]
    cap = spec.env.max_episode_steps
    assert (
        costs.steps_per_episode("maze8", cap, costs.rates(), "eps-per-step")
        == got["steps_per_episode"]
    )


def test_a_resumed_run_costs_only_what_is_left(round_rates):
    spec = resolve("maze8", "one-step", "paper")  # collect, practice, transfer, train
    # 10,000 x 0.01 + 10,000 x 0.5 + 0 + 300 x 20 x 1.0
    assert costs.phase_seconds(spec) == pytest.approx([100.0, 5_000.0, 0.0, 6_000.0])
    assert costs.estimate_seconds(spec) == pytest.approx(11_100.0)
    # 6,000 of the 10,000 practice updates left, then all of the training
    assert costs.estimate_seconds(spec, 1, 4_000) == pytest.approx(3_000.0 + 6_000.0)
    assert costs.estimate_seconds(spec, 2, 0) == pytest.approx(6_000.0)  # the transfer
    assert costs.estimate_seconds(spec, 3, 225) == pytest.approx(75 * 20.0)
    assert costs.estimate_seconds(spec, 4, 0) == 0.0  # past the last phase


def test_learning_starts_are_discounted_once_over_the_spells():
    # Atari budgets are in env steps; the first learning_starts steps do no update and
    # cost 1/20, however the schedule cuts the RL budget into spells
    spec = resolve("breakout", "iterative", "paper")
    per_phase = costs.phase_seconds(spec)
    assert per_phase is not None
    step = costs.rates()["seconds_per_env_step"]["breakout"]["value"]
    rl = [s for s, p in zip(per_phase, build_schedule(spec), strict=True) if isinstance(p, Train)]
    starts = spec.dqn.learning_starts
    n = costs.step_counts(spec).rl_env_steps
    assert sum(rl) == pytest.approx((n - starts + starts / 20) * step)
