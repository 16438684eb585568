"""The verdict rules' arithmetic: per-seed metrics, a comparison judged on the 95%
bootstrap interval of its difference (``judge``: less, greater, equal within a margin),
claims combined from their comparisons, claim 7's share rule, and each judged
comparison in words. ``report`` applies them to the claims."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from practicecli.results import stats
from practicecli.results.stats import difference_ci
from practicecli.thesis import analysis, experiments
from practicecli.thesis.claims import (
    EARLY,
    LATE,
    MARGIN,
    MIN_SEEDS,
    MOSTLY,
    Comparison,
    Metric,
    Relation,
    Verdict,
)


def _budget(runs: analysis.MethodRuns) -> float:
    s = runs.spec.schedule
    if s.budget_unit == "env_steps":
        return float(s.rl_budget)
    return float(runs.episodes["env_step"].max()) if len(runs.episodes) else 0.0


def _window_mean(runs: analysis.MethodRuns, lo: float, hi: float) -> np.ndarray:
    """Per seed, the mean return of the episodes ending in (lo, hi] of the RL budget
    (fractions of it); NaN for a seed with no such episode."""
    end = _budget(runs)
    out = []
    for seed in runs.seeds:
        d = runs.episodes[runs.episodes["seed"] == seed]
        x = d[(d["env_step"] > lo * end) & (d["env_step"] <= hi * end)]["return"]
        out.append(float(x.mean()) if len(x) else np.nan)
    return np.array(out)


def per_seed(runs: analysis.MethodRuns, metric: Metric) -> np.ndarray:
    """One number per seed (time: inf where the threshold is never reached)."""
    if metric in ("time", "final", "interactions"):
        scores = analysis.per_seed_scores(runs, experiments.THRESHOLDS[runs.env])
        return scores[{"time": "time", "final": "final", "interactions": "interactions"}[metric]]
    if metric == "early":
        return _window_mean(runs, -1.0, EARLY)
    return _window_mean(runs, 1.0 - LATE, 1.0)


def convergence_level(runs: analysis.MethodRuns) -> float:
    """The dotted lines of Fig. 5.7: the mean over seeds of the convergence level."""
    levels = per_seed(runs, "convergence")
    return float(np.nanmean(levels)) if np.isfinite(levels).any() else float("nan")


@dataclass(frozen=True)
class Judged:
    comparison: Comparison
    a: float  # statistic of a (median for times, mean otherwise)
    b: float
    low: float  # 95% interval of a - b
    high: float
    margin: float  # equal only
    verdict: str  # "supported", "not supported" or "inconclusive"


def judge(relation: Relation, low: float, high: float, margin: float = 0.0) -> str:
    """The verdict of one comparison from the interval of the difference a - b."""
    if math.isnan(low) or math.isnan(high):
        return "inconclusive"
    if relation == "less":
        return "supported" if high < 0 else "not supported" if low > 0 else "inconclusive"
    if relation == "greater":
        return "supported" if low > 0 else "not supported" if high < 0 else "inconclusive"
    if -margin <= low and high <= margin:
        return "supported"
    if low > margin or high < -margin:
        return "not supported"
    return "inconclusive"


def combine(verdicts: Sequence[str]) -> str:
    """All supported: supported; any not supported: not supported; else inconclusive."""
    if any(v == "not supported" for v in verdicts):
        return "not supported"
    if verdicts and all(v == "supported" for v in verdicts):
        return "supported"
    return "inconclusive"


def _return_range(*runs: analysis.MethodRuns) -> float:
    """The y-range of the compared methods' seed-mean curves (what the figure shows)."""
    values = []
    for r in runs:
        _, matrix, _ = analysis.seed_curves(r)
        seen = ~np.isnan(matrix).all(axis=0)  # grid points where some seed has a value
        mean = np.nanmean(matrix[:, seen], axis=0) if seen.any() else np.array([])
        values.append(mean)
    v = np.concatenate(values) if values else np.array([])
    return float(v.max() - v.min()) if len(v) else 0.0


def judge_comparison(
    c: Comparison, a_runs: analysis.MethodRuns, b_runs: analysis.MethodRuns
) -> Judged:
    statistic = "median" if c.metric == "time" else "mean"
    sa, sb, lo, hi = difference_ci(
        per_seed(a_runs, c.metric), per_seed(b_runs, c.metric), statistic
    )
    margin = 0.0
    if c.relation == "equal":
        budget = float(a_runs.spec.schedule.rl_budget)
        margin = MARGIN * (budget if c.metric == "time" else _return_range(a_runs, b_runs))
    return Judged(c, sa, sb, lo, hi, margin, judge(c.relation, lo, hi, margin))


def fmt(v: float) -> str:
    if math.isnan(v):
        return "n/a"
    if math.isinf(v) or abs(v) >= stats.CENSORED / 2:
        return "not reached" if v > 0 else "-not reached"
    return f"{v:,.0f}" if abs(v) >= 100 else f"{v:.1f}"


def _fmt_diff(v: float) -> str:
    if abs(v) >= stats.CENSORED / 2:
        return "+never" if v > 0 else "-never"
    return fmt(v)


def describe(j: Judged) -> str:
    c = j.comparison
    stat = "median" if c.metric == "time" else "mean"
    margin = f", margin ±{fmt(j.margin)}" if c.relation == "equal" else ""
    never = stats.CENSORED / 2
    if j.a >= never and j.b >= never and j.low == j.high == 0.0:
        # every resample's two medians are 'never': the interval [0, 0] measures nothing
        difference = ": none to measure, both medians are 'never' in every resample"
    else:
        difference = f" 95% CI [{_fmt_diff(j.low)}, {_fmt_diff(j.high)}]{margin}"
    return (
        f"- {c.env} {c.metric}: {c.a} {stat} {fmt(j.a)}, {c.b} {fmt(j.b)}; "
        f"difference {c.a} - {c.b}{difference} "
        f"→ {c.relation} ({c.a} vs {c.b}): **{j.verdict}**"
    )


def per_seed_stay(runs: analysis.MethodRuns) -> np.ndarray:
    """Per seed, when the moving average starts to stay at or above the threshold."""
    return analysis.per_seed_scores(runs, experiments.THRESHOLDS[runs.env])["stay"]


def claim7_verdict(shares: np.ndarray) -> tuple[str, float, float]:
    """(verdict, low, high) of claim 7 from the per-seed shares of identical filters."""
    shares = np.asarray(shares, dtype=float)
    shares = shares[~np.isnan(shares)]
    if len(shares) == 0:
        return "inconclusive", float("nan"), float("nan")
    lo, hi = stats.bootstrap_ci(shares)
    verdict = "supported" if lo >= MOSTLY else "not supported" if hi < MOSTLY else "inconclusive"
    return verdict, lo, hi


def claim7_combined(
    parts: Sequence[tuple[str, str]], seeds: set[int], profiles: Mapping[str, str]
) -> Verdict:
    """Claim 7's verdict over its figures (fig6.1 maze, fig6.2 Atari): one verdict per
    figure judged, (environment, category), combined as a claim's comparisons are; made
    inconclusive where only one of the two could be judged."""
    partial = ["one of the two figures only"] if len(parts) < 2 else []
    combined = Verdict(combine([v for _, v in parts]), parts=tuple(parts))
    return caveated(combined, seeds, profiles, partial)


def n_seeds(n: int, what: str = "") -> str:
    """ "1 seed", "5 seeds", "3 paper seeds" (``what`` "paper ")."""
    return f"{n} {what}seed{'' if n == 1 else 's'}"


def caveated(
    verdict: Verdict, seeds: set[int], profiles: Mapping[str, str], caveats: Sequence[str] = ()
) -> Verdict:
    """The verdict the numbers give, made inconclusive by too few seeds, a shrunk
    profile or the given ``caveats``, with every reason once: "inconclusive (shrunk
    profile `quick`, intervals overlap)", or "inconclusive (only 2 seeds); the numbers
    lean: supported". ``profiles`` maps each judged environment to its runs' profile;
    where they differ, each shrunk one is named with its environment."""
    caveats = list(caveats)
    if seeds and min(seeds) < MIN_SEEDS:
        caveats.append(f"only {n_seeds(min(seeds))}")
    shrunk = {env: p for env, p in profiles.items() if p != "paper"}
    if len(set(profiles.values())) > 1:  # panels at different profiles: name the shrunk ones
        caveats += [f"shrunk profile `{p}` for {env}" for env, p in shrunk.items()]
    elif shrunk:
        caveats.append(f"shrunk profile `{next(iter(shrunk.values()))}`")
    if not caveats:
        return verdict
    if verdict.category == "inconclusive" and not verdict.parts and not verdict.infeasible:
        # nothing to lean on, or the same lean: one list of reasons, these first
        return dataclasses.replace(verdict, caveats=(*caveats, *verdict.caveats))
    return Verdict("inconclusive", caveats=tuple(caveats), lean=verdict)
