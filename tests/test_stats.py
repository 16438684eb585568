from __future__ import annotations

import numpy as np
import pytest

from practicecli.results import stats


def test_bootstrap_ci_is_fixed_by_its_seed_and_brackets_the_mean():
    x = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    a = stats.bootstrap_ci(x)
    assert a == stats.bootstrap_ci(x)  # fixed seed: identical twice
    assert a[0] < x.mean() < a[1]
    # the percentile interval of a resampled mean lies within [min, max]
    assert a[0] >= 1.0 and a[1] <= 10.0
    assert stats.bootstrap_ci(np.array([5.0])) == (5.0, 5.0)
    assert stats.bootstrap_ci(np.array([2.0, 2.0, 2.0])) == (2.0, 2.0)


def test_iqm_of_a_known_sample():
    # trim 25% from each end of 1..8: mean of 3, 4, 5, 6 = 4.5
    assert stats.iqm(np.arange(1, 9)) == 4.5
    # an outlier does not move the IQM
    assert stats.iqm(np.array([1, 2, 3, 4, 5, 6, 7, 1000])) == 4.5


def test_probability_of_improvement_of_known_samples():
    assert stats.probability_of_improvement(np.array([3.0, 4.0]), np.array([1.0, 2.0])) == 1.0
    assert stats.probability_of_improvement(np.array([1.0, 2.0]), np.array([3.0, 4.0])) == 0.0
    # pairs (2>1, 2<3, 2=2) -> (1 + 0 + 0.5) / 3
    assert stats.probability_of_improvement(np.array([2.0]), np.array([1.0, 3.0, 2.0])) == 0.5
    x, y = np.array([1.0, 5.0, 6.0]), np.array([2.0, 3.0, 4.0])
    assert stats.probability_of_improvement(x, y) == pytest.approx(6 / 9)
    lo, hi = stats.probability_of_improvement_ci(x, y)
    assert 0.0 <= lo <= 6 / 9 <= hi <= 1.0


def test_first_crossing_and_censoring():
    x = np.arange(1, 6)
    assert stats.first_crossing(x, np.array([-5, -1, 0, 3, -2]), 0.0) == 3
    assert stats.first_crossing(x, np.array([-5, -1, -1, -3, -2]), 0.0) == float("inf")
    t = stats.time_to_threshold(np.array([10.0, 20.0, 30.0, np.inf, np.inf]))
    assert t.median == 30.0 and t.reached == 0.6
    t = stats.time_to_threshold(np.array([10.0, np.inf, np.inf]))
    assert t.median == float("inf") and t.high == float("inf")


def test_on_grid_is_a_step_function_without_extrapolation():
    out = stats.on_grid(np.array([10.0, 20.0]), np.array([1.0, 2.0]), np.array([0, 10, 15, 20, 25]))
    assert np.array_equal(out[1:4], [1.0, 1.0, 2.0])
    assert np.isnan(out[0]) and np.isnan(out[4])


def test_curve_band_counts_only_seeds_with_values():
    m = np.array([[1.0, 2.0, 3.0], [3.0, 4.0, np.nan]])
    mean, low, high, n = stats.curve_band(m)
    assert np.array_equal(mean, [2.0, 3.0, 3.0])
    assert np.array_equal(n, [2, 2, 1])
    assert low[2] == high[2] == 3.0
    assert low[0] <= 2.0 <= high[0]
    again = stats.curve_band(m)
    assert np.array_equal(again[1], low, equal_nan=True)


def test_moving_average_counts_only_full_windows():
    got = stats.moving_average(np.array([0.0, 2.0, 4.0, 6.0]), 2)
    assert np.isnan(got[0]) and np.allclose(got[1:], [1, 3, 5])
    assert np.isnan(stats.moving_average(np.array([5.0, 5.0]), 3)).all()
    # for drawing, the mean so far until the window fills
    assert np.allclose(
        stats.moving_average(np.array([0.0, 2.0, 4.0, 6.0]), 3, full=False), [0, 1, 2, 4]
    )
    # A lucky first episode does not reach a threshold on its own.
    smooth = stats.moving_average(np.array([20.0] + [-50.0] * 9 + [40.0] * 10), 10)
    # Episode 15's window (6-15): (5 * -50 + 5 * 40) / 10 = -5; episode 16's: (4 * -50 +
    # 6 * 40) / 10 = +4, the first at or above 0.
    assert stats.first_crossing(np.arange(1, 21), smooth, 0.0) == 16


def test_linear_cka_hand_values():
    from practicecli.thesis.similarity import linear_cka

    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 6))
    q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    assert linear_cka(x, x) == pytest.approx(1.0)
    assert linear_cka(x, 3.0 * x @ q + 7.0) == pytest.approx(1.0)  # rotation, scale, shift
    # two features, each centred column orthogonal to the other's: CKA 0
    a = np.array([[1.0], [-1.0], [1.0], [-1.0]])
    b = np.array([[1.0], [1.0], [-1.0], [-1.0]])
    assert linear_cka(a, b) == pytest.approx(0.0)
    # by hand: centred x = (-1, 0, 1); Y'X = (0, 1), so the numerator is 1; ||X'X|| = 2,
    # ||Y'Y|| = ||[[2/3, -1/3], [-1/3, 2/3]]|| = sqrt(10)/3: CKA = 3 / (2 sqrt(10))
    x3 = np.array([[0.0], [1.0], [2.0]])
    y3 = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    assert linear_cka(x3, y3) == pytest.approx(3 / (2 * np.sqrt(10)))
    assert linear_cka(y3, x3) == pytest.approx(3 / (2 * np.sqrt(10)))
    # more features than states (conv 1: 12,800 features, 256 states): the same value
    # as the feature-space form ||Y'X||^2 / (||X'X|| ||Y'Y||)
    wide_x, wide_y = rng.normal(size=(8, 300)), rng.normal(size=(8, 200))
    wx, wy = wide_x - wide_x.mean(0), wide_y - wide_y.mean(0)
    norm = np.linalg.norm
    direct = norm(wy.T @ wx) ** 2 / (norm(wx.T @ wx) * norm(wy.T @ wy))
    assert linear_cka(wide_x, wide_y) == pytest.approx(direct)


def test_filter_dissimilarity_hand_values():
    from practicecli.thesis.similarity import filter_dissimilarity

    base = np.array([[[0.0, 1.0], [2.0, 3.0]]])
    maps_a = np.concatenate([base, base, base, np.zeros((1, 2, 2))])
    maps_b = np.concatenate([2 * base + 1, -base, np.zeros((1, 2, 2)), np.zeros((1, 2, 2))])
    d = filter_dissimilarity(maps_a, maps_b)
    # same up to scale: 0; negated: 2; dead in one only: 1; dead in both: nothing to
    # compare (NaN), not "identical"
    assert d[:3].tolist() == pytest.approx([0.0, 2.0, 1.0]) and np.isnan(d[3])


def test_probability_of_improvement_and_its_interval_leave_out_nan_seeds_alike():
    x = np.array([3.0, 4.0, np.nan, 5.0])
    y = np.array([1.0, 4.0, 2.0])
    # pairs of the 3 scored seeds of x with the 3 of y: (3>1, 3>2), (4>1, 4=4, 4>2),
    # (5 > all three): 7 wins and 1 tie over 9 pairs
    assert stats.probability_of_improvement(x, y) == pytest.approx(7.5 / 9)
    lo, hi = stats.probability_of_improvement_ci(x, y)
    lo2, hi2 = stats.probability_of_improvement_ci(x[~np.isnan(x)], y)
    assert (lo, hi) == (lo2, hi2) and lo <= 7.5 / 9 <= hi
    assert np.isnan(stats.probability_of_improvement(np.array([np.nan]), y))
