"""Statistics over seeds: bootstrap intervals, common grids, thresholds, IQM, P(improvement).

Data contract: a *curve matrix* is (n_seeds, n_x), one row per seed on a common x
grid, NaN where a seed has no value (it ended earlier). A *score vector* is one
number per seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

BOOTSTRAP_SEED = 0
N_RESAMPLES = 2_000
CONFIDENCE = 0.95
CENSORED = 1e300  # stands for 'never reached' inside medians (sums stay finite)


def bootstrap_ci(
    values: np.ndarray, statistic: str = "mean", seed: int = BOOTSTRAP_SEED
) -> tuple[float, float]:
    """95% percentile bootstrap interval of the mean (or median) of one score vector.

    Fewer than two finite values give a degenerate interval at the value itself.
    """
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    if len(v) == 0:
        return (np.nan, np.nan)
    if len(v) == 1 or np.all(v == v[0]):
        return (float(v[0]), float(v[0]))
    func = np.mean if statistic == "mean" else np.median
    res = stats.bootstrap(
        (v,),
        func,
        confidence_level=CONFIDENCE,
        n_resamples=N_RESAMPLES,
        method="percentile",
        random_state=np.random.default_rng(seed),
    )
    return (float(res.confidence_interval.low), float(res.confidence_interval.high))


def _iqm_axis(a: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.asarray(stats.trim_mean(a, 0.25, axis=axis))


# The aggregate of a curve over seeds at each x (`practice plot --estimator`): each takes
# an array and an axis, so the bootstrap runs vectorised.
ESTIMATORS: dict[str, Any] = {"mean": np.mean, "median": np.median, "iqm": _iqm_axis}


def curve_band(
    matrix: np.ndarray, seed: int = BOOTSTRAP_SEED, estimator: str = "mean"
) -> tuple[np.ndarray, ...]:
    """An estimator over seeds (mean by default; median or IQM) and its 95% bootstrap
    band at every x of a curve matrix.

    Returns (estimate, low, high, n_seeds) arrays of length n_x; only seeds with a value
    at x count there.
    """
    f = ESTIMATORS[estimator]
    m = np.asarray(matrix, dtype=float)
    n_x = m.shape[1]
    mean = np.full(n_x, np.nan)
    low = np.full(n_x, np.nan)
    high = np.full(n_x, np.nan)
    count = (~np.isnan(m)).sum(axis=0)
    rng = np.random.default_rng(seed)
    for k in np.unique(count):
        if k == 0:
            continue
        cols = np.nonzero(count == k)[0]
        # Seeds with values at these columns, as a (k, n_cols) block.
        block = np.array([m[~np.isnan(m[:, c]), c] for c in cols]).T
        mean[cols] = f(block, axis=0)
        if k == 1:
            low[cols] = high[cols] = block[0]
            continue
        res = stats.bootstrap(
            (block,),
            f,
            axis=0,
            confidence_level=CONFIDENCE,
            n_resamples=N_RESAMPLES,
            method="percentile",
            random_state=rng,
        )
        lo = np.asarray(res.confidence_interval.low)
        hi = np.asarray(res.confidence_interval.high)
        # A column where every seed agrees has no spread: scipy gives NaN there.
        same = np.all(block == block[0], axis=0)
        low[cols] = np.where(same, block[0], lo)
        high[cols] = np.where(same, block[0], hi)
    return mean, low, high, count


def on_grid(x: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Resample one seed's curve onto ``grid``: the last value at or before each grid x
    (a step function, as logged), NaN before the first and after the last x."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    g = np.asarray(grid, dtype=float)
    out = np.full(len(g), np.nan)
    if len(x) == 0:
        return out
    idx = np.searchsorted(x, g, side="right") - 1
    inside = (idx >= 0) & (g <= x[-1])
    out[inside] = y[idx[inside]]
    return out


def moving_average(y: np.ndarray, window: int, full: bool = True) -> np.ndarray:
    """Mean of the last ``window`` values at each point. ``full`` (for thresholds): NaN
    until ``window`` values exist, so one lucky first episode cannot "reach" what a
    10-episode mean is meant to reach; otherwise (for drawing a curve) the mean of the
    values so far until the window fills."""
    y = np.asarray(y, dtype=float)
    if window <= 1 or len(y) == 0:
        return y.copy()
    c = np.cumsum(np.insert(y, 0, 0.0))
    out = np.full(len(y), np.nan)
    if len(y) >= window:
        out[window - 1 :] = (c[window:] - c[:-window]) / window
    if not full:
        head = min(window - 1, len(y))
        out[:head] = c[1 : head + 1] / np.arange(1, head + 1)
    return out


def first_crossing(x: np.ndarray, y: np.ndarray, threshold: float) -> float:
    """First x where y >= threshold; +inf if never (a censored seed)."""
    hit = np.nonzero(np.asarray(y, dtype=float) >= threshold)[0]
    return float(np.asarray(x)[hit[0]]) if len(hit) else float("inf")


def first_stay(x: np.ndarray, y: np.ndarray, threshold: float) -> float:
    """The first x from which y stays >= threshold to the end (NaN, an unfilled window,
    counts as below); +inf if y ends below it. A seed that reaches the threshold and
    falls back has a first crossing but a later (or no) stay."""
    below = np.nonzero(~(np.asarray(y, dtype=float) >= threshold))[0]
    start = below[-1] + 1 if len(below) else 0
    return float(np.asarray(x)[start]) if start < len(x) else float("inf")


@dataclass(frozen=True)
class TimeToThreshold:
    """Median time to threshold over seeds, censored seeds kept as 'not reached'."""

    median: float  # +inf when half the seeds or more never reached it
    low: float
    high: float
    reached: float  # fraction of seeds that reached the threshold
    n: int


def time_to_threshold(times: np.ndarray, seed: int = BOOTSTRAP_SEED) -> TimeToThreshold:
    """Median of per-seed times (inf = censored) with a percentile bootstrap interval.

    Censored seeds are not dropped: they sort above every finite time, so they push
    the median up, and the interval's upper end is inf when resamples can be mostly
    censored.
    """
    t = np.asarray(times, dtype=float)
    n = len(t)
    reached = float(np.isfinite(t).mean()) if n else 0.0
    if n == 0:
        return TimeToThreshold(np.nan, np.nan, np.nan, 0.0, 0)
    big = np.where(np.isfinite(t), t, CENSORED)
    med = float(np.median(big))
    if n == 1 or np.all(big == big[0]):
        lo = hi = med
    else:
        rng = np.random.default_rng(seed)
        draws = rng.integers(0, n, size=(N_RESAMPLES, n))
        meds = np.median(big[draws], axis=1)
        lo, hi = (float(v) for v in np.quantile(meds, [0.025, 0.975], method="lower"))

    def fix(v: float) -> float:
        return float("inf") if v >= CENSORED / 2 else v

    return TimeToThreshold(fix(med), fix(lo), fix(hi), reached, n)


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% (scipy.stats.trim_mean, 25% cut)."""
    s = np.asarray(scores, dtype=float).ravel()
    s = s[~np.isnan(s)]
    return float(stats.trim_mean(s, 0.25)) if len(s) else float("nan")


def _finite_pairs(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both samples without NaN (a seed with no score): the NaN policy of the estimate
    and of its interval, which must agree."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return x[~np.isnan(x)], y[~np.isnan(y)]


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + ½ P(X = Y) over all n·m pairs: the Mann-Whitney U statistic / (n m).
    Seeds without a score (NaN) are left out of both samples; none left gives NaN."""
    x, y = _finite_pairs(x, y)
    if len(x) == 0 or len(y) == 0:
        return float("nan")
    u = stats.mannwhitneyu(x, y, alternative="two-sided").statistic
    return float(u) / (len(x) * len(y))


def probability_of_improvement_ci(
    x: np.ndarray, y: np.ndarray, seed: int = BOOTSTRAP_SEED
) -> tuple[float, float]:
    """95% bootstrap interval of P(X > Y), resampling each sample's seeds independently;
    NaN seeds are left out, as in ``probability_of_improvement``."""
    x, y = _finite_pairs(x, y)
    if len(x) < 2 or len(y) < 2:
        p = probability_of_improvement(x, y)
        return (p, p)
    rng = np.random.default_rng(seed)
    vals = np.empty(N_RESAMPLES)
    for i in range(N_RESAMPLES):
        xs = x[rng.integers(0, len(x), len(x))]
        ys = y[rng.integers(0, len(y), len(y))]
        vals[i] = (np.sum(xs[:, None] > ys[None, :]) + 0.5 * np.sum(xs[:, None] == ys[None, :])) / (
            len(x) * len(y)
        )
    lo, hi = np.quantile(vals, [0.025, 0.975])
    return (float(lo), float(hi))


def stratified_iqm_ci(matrix: np.ndarray, seed: int = BOOTSTRAP_SEED) -> tuple[float, float, float]:
    """(IQM, low, high): the interquartile mean of a *score matrix* (n_runs, n_tasks),
    every entry pooled, with a 95% stratified percentile bootstrap interval: each
    resample draws runs with replacement within each task (column) on its own, as
    rliable does (Agarwal et al. 2021, ``StratifiedBootstrap``). NaN entries (a task
    with fewer runs) are left out of their column."""
    m = np.asarray(matrix, dtype=float)
    columns = [c[~np.isnan(c)] for c in m.T]
    columns = [c for c in columns if len(c)]
    if not columns:
        return (float("nan"), float("nan"), float("nan"))
    point = iqm(np.concatenate(columns))
    rng = np.random.default_rng(seed)
    draws = np.empty(N_RESAMPLES)
    for i in range(N_RESAMPLES):
        pooled = np.concatenate([c[rng.integers(0, len(c), len(c))] for c in columns])
        draws[i] = stats.trim_mean(pooled, 0.25)
    lo, hi = np.quantile(draws, [(1 - CONFIDENCE) / 2, (1 + CONFIDENCE) / 2])
    return (point, float(lo), float(hi))


def difference_ci(
    a: np.ndarray, b: np.ndarray, statistic: str, seed: int = BOOTSTRAP_SEED
) -> tuple[float, float, float, float]:
    """(stat a, stat b, low, high): the statistic of each sample and the 95% percentile
    bootstrap interval of their difference, seeds resampled within each sample. Times use
    the median with 'never' above every finite time (``CENSORED``); NaN seeds drop."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a, b = a[~np.isnan(a)], b[~np.isnan(b)]
    if len(a) == 0 or len(b) == 0:
        return (np.nan, np.nan, np.nan, np.nan)
    if statistic == "median":
        a = np.where(np.isfinite(a), a, CENSORED)
        b = np.where(np.isfinite(b), b, CENSORED)
    func = np.median if statistic == "median" else np.mean
    rng = np.random.default_rng(seed)
    ia = rng.integers(0, len(a), size=(N_RESAMPLES, len(a)))
    ib = rng.integers(0, len(b), size=(N_RESAMPLES, len(b)))
    diffs = func(a[ia], axis=1) - func(b[ib], axis=1)
    lo, hi = np.quantile(diffs, [0.025, 0.975], method="lower")
    return (float(func(a)), float(func(b)), float(lo), float(hi))
