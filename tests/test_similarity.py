"""Claim 7's activation comparison (practicecli/thesis/similarity.py) on hand-made activations:
each filter's mean map subtracted, filters dead in both networks excluded and counted,
every seed pooled, and the maze's whole observation set as the states."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from practicecli.envs import registry
from practicecli.specs.profiles import resolve
from practicecli.thesis import similarity


def maps(*filters: np.ndarray) -> np.ndarray:
    """(states, filters, 1, 2) activations from one (states, 2) array per filter."""
    return np.stack([f.reshape(-1, 1, 2) for f in filters], axis=1)


def test_each_filters_mean_map_is_subtracted_before_correlating():
    v = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])  # varies over states
    background = np.full((4, 2), 50.0)  # the static part, the same in every state
    a = maps(background + v, background + v, background + v)
    b = maps(background - v, 3.0 * v, background)
    corr = similarity.filter_correlation(a, b)
    # without the subtraction the 50s dominate and filter 0 reads about +1; with it, the
    # varying parts are opposite: -1. Filter 1: the same variation scaled: +1. Filter 2
    # varies in one network and is constant in the other: 0, not "identical"
    assert corr.tolist() == pytest.approx([-1.0, 1.0, 0.0])


def test_a_filter_dead_in_both_networks_is_excluded_and_counted():
    v = np.array([[1.0, 2.0], [3.0, 1.0], [0.0, 0.0]])
    dead = np.zeros((3, 2))
    a, b = maps(v, dead, dead), maps(v, dead, v)
    corr = similarity.filter_correlation(a, b)
    assert corr[0] == pytest.approx(1.0) and np.isnan(corr[1]) and corr[2] == 0.0
    # filter 1 is dead in both, filter 2 dead in a only (it varies in b): scored 0 above
    assert similarity.dead_filters(a).tolist() == [False, True, True]
    assert similarity.dead_filters(b).tolist() == [False, True, False]
    s = similarity.SeedSimilarity(0, corr, {}, {}, np.zeros(0), np.zeros(0), dead_one=1)
    assert s.dead == 1
    assert s.share_same == pytest.approx(0.5)  # of the 2 live filters, 1 is >= 0.9
    two = similarity.Pooled([s, dataclasses.replace(s, seed=1, dead_one=3)])
    assert (two.dead, two.dead_one) == (2, 4)


def seed(number: int, corr: list[float]) -> similarity.SeedSimilarity:
    return similarity.SeedSimilarity(number, np.array(corr), {}, {}, np.zeros(0), np.zeros(0))


def test_every_seed_is_pooled():
    pooled = similarity.Pooled(
        [seed(0, [0.95, 0.2, np.nan, 0.99]), seed(1, [0.5, np.nan, np.nan, 0.91])],
        reference={0: np.array([0.1, 0.95, np.nan, 0.3])},
    )
    assert pooled.shares.tolist() == pytest.approx([2 / 3, 1 / 2])
    assert sorted(pooled.correlations.tolist()) == [0.2, 0.5, 0.91, 0.95, 0.99]
    assert pooled.dead == 3  # 1 in seed 0, 2 in seed 1
    assert pooled.reference_share() == pytest.approx(1 / 3)  # base: 1 of 3 live filters


def test_the_maze_states_are_the_agent_on_every_free_cell():
    spec = resolve("maze8", "one-step", "paper")
    layout = registry.layout_of(spec)
    free = [(r, c) for r in range(layout.size) for c in range(layout.size)
            if not layout.is_wall(r, c)]  # fmt: skip
    states = similarity.states_of(spec, 0)
    assert len(states) == len(free) > 1
    assert states.dtype == np.uint8
    assert len({s.tobytes() for s in states}) == len(free)  # each cell a different image


def test_the_report_takes_the_median_dead_filters_of_the_stages_every_seed_has():
    def seed_at(i: int, dead_at: dict) -> similarity.SeedSimilarity:
        return similarity.SeedSimilarity(i, np.zeros(64), {}, {}, np.zeros(0), np.zeros(0),
                                         dead_at=dead_at)  # fmt: skip

    c = {"conv2": 0}
    pooled = similarity.Pooled([
        seed_at(0, {"after practice": c | {"conv3": 54}, "Q network after RL": c | {"conv3": 26},
                    "base DQN after RL": c | {"conv3": 6}}),
        seed_at(1, {"after practice": c | {"conv3": 58}, "Q network after RL": c | {"conv3": 34}}),
        seed_at(2, {"after practice": c | {"conv3": 63}, "Q network after RL": c | {"conv3": 55}}),
    ])  # fmt: skip
    # base's stage is in seed 0 only: left out, not a median of one
    assert pooled.dead_medians() == {"after practice": 58.0, "Q network after RL": 34.0}
    assert similarity.Pooled([]).dead_medians() == {}
    assert pooled.dead_words() == (
        "; dead conv-3 filters of 64, median over seeds: after practice 58, Q network after RL 34"
    )
    assert similarity.Pooled([]).dead_words() == ""
