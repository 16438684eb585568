"""Figures as data (practicecli/thesis/experiments.py): ids, targets, the runs a plan needs."""

from __future__ import annotations

import pytest

from practicecli.errors import UsageError
from practicecli.specs import readings
from practicecli.thesis import experiments


def test_targets_expand_in_order_without_repeats_and_all_means_every_figure():
    figs = experiments.expand_targets(["fig5.10", "fig5.5", "fig5.10"])
    assert [f.id for f in figs] == ["fig5.10", "fig5.5"]
    assert [f.id for f in experiments.expand_targets(["all"])] == list(experiments.FIGURES)
    with pytest.raises(UsageError, match=r"unknown figure 'fig9\.9'.* \(valid: fig5\.1, "):
        experiments.expand_targets(["fig9.9"])


def test_run_keys_follow_the_panels_once_each():
    fig = experiments.get_figure("fig5.10")  # (a) maze8, (b) maze16, three methods each
    assert fig.run_keys() == [
        (env, m) for env in ("maze8", "maze16") for m in ("base", "one-step", "iterative")
    ]


def test_a_plan_is_every_needed_run_times_every_seed_filtered_by_method_and_env():
    plan = experiments.plan_runs(["fig5.5", "fig5.10"], "smoke", {}, [0, 1])
    keys = [(s.env.id, s.method, seed) for s, seed in plan]
    # fig5.5's two maze8 runs are fig5.10's too: 6 runs x 2 seeds, no repeats
    assert len(keys) == len(set(keys)) == 12
    only = experiments.plan_runs(["fig5.10"], "smoke", {}, [0], ["iterative"], ["maze16"])
    assert [(s.env.id, s.method, seed) for s, seed in only] == [("maze16", "iterative", 0)]
    assert experiments.plan_runs(["table5.1", "fig5.1"], "smoke", {}, [0]) == []  # no runs
    with pytest.raises(UsageError, match="shared"):
        experiments.plan_runs(["fig5.5"], "smoke", {}, [0], ["shared"])


def test_file_names_carry_a_reading_other_than_the_default():
    fig = experiments.get_figure("fig5.5")
    assert experiments.file_name(fig, None) == "fig5.5"
    other = next(n for n in readings.READINGS if n != readings.DEFAULT_READING)
    assert experiments.file_name(fig, other) == f"fig5.5-{other}"
