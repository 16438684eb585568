"""Seed aggregates of a reward figure into parquet: mean, band, IQM and seed count per
point of a common grid, per panel and method, with each panel's profile."""

from __future__ import annotations

import pytest
from test_report import maze

from practicecli.thesis import aggregate, experiments, report


def test_a_figure_aggregates_to_one_row_per_point_and_method(results):
    # one-step's seeds switch from -100 to +10 after 30-34 episodes, base's after 100-104
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34])
    maze(results, "maze8", "base", [100, 101, 102, 103, 104])
    fig = experiments.get_figure("fig5.5")
    df = aggregate.aggregate_figure(results, fig, None, report.readings.get("careful"))
    assert sorted(df["method"].unique()) == ["base", "one-step"]
    assert (df.groupby("method").size() == 300).all()  # episodes 1..300 on the grid
    last = df[df["x"] == 300].set_index("method")
    assert last["mean"].tolist() == pytest.approx([10.0, 10.0])  # every seed at +10
    assert last["iqm"].tolist() == pytest.approx([10.0, 10.0])
    assert (df["n_seeds"] == 5).all() and set(df["profile"]) == {"paper"}
    first = df[df["x"] == 1].set_index("method")["mean"]
    assert first.tolist() == pytest.approx([-100.0, -100.0])
    assert set(df["x_unit"]) == {"episodes"} and set(df["reading"]) == {"careful"}
