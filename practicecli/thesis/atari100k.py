"""The project's own question at the Atari 100k budget (not the thesis's), and the
reference scores that put a 100k result in context.

At the quick profile an Atari run trains for 100,000 agent steps (400,000 frames): the
budget of the Atari 100k benchmark (Kaiser et al. 2019), where data-efficient methods are
compared. There the thesis's thresholds are mostly out of reach, so its claims stay
inconclusive at quick; this module asks what 100k can answer, declared before the runs:

    Does one-step practice raise DQN's score at 100,000 agent steps, on each game?

- **Statistic**, per seed: the final evaluation's score (``eval.final_*``: 30 games at
  ε = 0.05, Nature DQN's protocol) after the 100,000 steps, human-normalised:
  HNS = (score - random) / (human - random), with ``RANDOM`` and ``HUMAN`` below.
- **Difference**: mean HNS over one-step's seeds minus mean over base's.
- **Interval**: its 95% percentile bootstrap, seeds resampled within each method
  (``stats.difference_ci``: 2,000 resamples, seed 0).
- **Margin**: ``MARGIN_HNS`` = 0.02 HNS, under one point in each of the three games
  (Pong 0.71, Breakout 0.58, Freeway 0.59 points).
- **Rule**: *yes* (practice raises the score) if the whole interval is above 0; *no* if
  the whole interval is below the margin (any rise is smaller than 0.02 HNS); else
  *inconclusive*. Fewer than ``MIN_SEEDS`` seeds of either method make it inconclusive,
  saying which way the numbers lean; runs at any other RL budget than 100,000 steps do
  not answer it.

The sensitivity arm (``one-step-practice4x``, 3 seeds, Breakout) is judged by
``sensitivity_verdict``: the mean over seeds 0-2 of the per-seed difference of its HNS
from one-step's of the same seed (the two share the seed's initialisation, practice data
and game starts: a paired comparison), with the 95% percentile bootstrap interval of that
mean (``stats.bootstrap_ci``); *sensitive* (the 100k verdict depends on quick's shrunk
practice) if the whole interval lies outside ±``MARGIN_HNS``, *not sensitive* if it lies
inside, else inconclusive. Fewer than its 3 seeds make it inconclusive, saying which way
the numbers lean.
"""

from __future__ import annotations

import math

import numpy as np

from practicecli.results import stats
from practicecli.results.store import Store
from practicecli.specs.profiles import resolve
from practicecli.thesis import analysis, experiments
from practicecli.thesis.analysis import MethodRuns

GAMES = ("pong", "breakout", "freeway")
BUDGET = 100_000  # agent steps (RL env steps): the Atari 100k benchmark's
MARGIN_HNS = 0.02
MIN_SEEDS = 5
SENSITIVITY_SEEDS = 3

# Random and human reference scores, as in Dopamine's labs/atari_100k/normalization_utils.py
# (the same values as in the SPR paper, Schwarzer et al. 2021, Table 4).
RANDOM = {"pong": -20.7, "breakout": 1.7, "freeway": 0.0}
HUMAN = {"pong": 14.6, "breakout": 30.5, "freeway": 29.6}
REFERENCE_SOURCE = "Dopamine, dopamine/labs/atari_100k/normalization_utils.py"

# Published results at the 100k budget (100,000 agent steps, 400,000 frames), per game:
# (value, source). Each was checked against the source named beside it.
PUBLISHED: dict[str, dict[str, tuple[float, str]]] = {
    "DER": {  # data-efficient Rainbow, van Hasselt et al. 2019
        "pong": (-19.3, "der"),
        "breakout": (1.9, "der"),
        "freeway": (27.9, "der"),
    },
    "DrQ(ε)": {  # DrQ as rerun by Agarwal et al. 2021 (rliable), 100 runs, mean
        "pong": (-9.06, "rliable"),
        "breakout": (19.76, "rliable"),
        "freeway": (20.26, "rliable"),
    },
    "SPR": {  # Schwarzer et al. 2021, 100 runs in rliable's data, mean
        "pong": (-5.41, "rliable"),
        "breakout": (19.58, "rliable"),
        "freeway": (19.28, "rliable"),
    },
}
# Dopamine's DQN (Nature settings, sticky actions), mean training return over the first
# 250,000 agent steps (iteration 0), mean of its 5 runs.
DOPAMINE_DQN_250K = {"pong": -20.349, "breakout": 1.641, "freeway": 0.0146}
SOURCES = {
    "reference": "Random and Human: Dopamine, `dopamine/labs/atari_100k/normalization_utils.py` "
    "(`ATARI_RANDOM_SCORES`, `ATARI_HUMAN_SCORES`)",
    "der": "DER: van Hasselt, Hessel and Aslanides 2019, 'When to use parametric models in "
    "reinforcement learning?', as tabulated in the SPR code (mila-iqia/spr, "
    "`src/rlpyt_utils.py`, `atari_der_scores`)",
    "rliable": "DrQ(ε) and SPR: the per-run Atari 100k scores of Agarwal et al. 2021, 'Deep "
    "Reinforcement Learning at the Edge of the Statistical Precipice' (rliable's data, "
    "`atari_100k/DrQ(eps).json` and `SPR.json`, 100 runs each), the mean over runs; the "
    "same values are the SPR column of Alonso et al. 2024 (DIAMOND), Table 6",
    "dopamine": "Dopamine DQN: google/dopamine, `baselines/atari/data/{pong,breakout,"
    "freeway}.json`, agent DQN, iteration 0 (the first 250,000 agent steps, training "
    "episodes, sticky actions), mean of its 5 runs",
    "nature": "Evaluation protocol: Mnih et al. 2015, 'Human-level control through deep "
    "reinforcement learning', Methods (Evaluation procedure): 30 games at ε = 0.05, at "
    "most 5 minutes (18,000 frames) each, random no-op starts",
}

QUESTION = "Does one-step practice raise DQN's score at 100,000 agent steps?"
RULE = (
    "per seed, the final evaluation's score (30 games at ε = 0.05) after 100,000 agent "
    "steps, human-normalised; the difference of the mean over one-step's seeds minus "
    "base's, with its 95% bootstrap interval (seeds resampled within each method); "
    f"yes if the whole interval is above 0, no if it is wholly below the margin "
    f"{MARGIN_HNS} HNS, else inconclusive; fewer than {MIN_SEEDS} seeds per method: "
    "inconclusive, saying which way the numbers lean"
)
SENSITIVITY_RULE = (
    f"Breakout, seeds 0-{SENSITIVITY_SEEDS - 1}: the mean of the per-seed difference "
    "HNS(one-step-practice4x) - HNS(one-step), same seed, with its 95% bootstrap interval "
    "(seeds resampled); sensitive if the whole "
    f"interval lies outside ±{MARGIN_HNS} HNS, not sensitive if wholly inside, else "
    f"inconclusive; fewer than {SENSITIVITY_SEEDS} seeds: inconclusive, saying which way "
    "the numbers lean"
)


def hns(game: str, score: float | np.ndarray) -> np.ndarray:
    """Human-normalised score: (score - random) / (human - random)."""
    return (np.asarray(score, dtype=float) - RANDOM[game]) / (HUMAN[game] - RANDOM[game])


def question_verdict(low: float, high: float, n_a: int, n_b: int) -> str:
    """The 100k question's verdict from the 95% interval of mean HNS (one-step - base)."""
    if math.isnan(low) or math.isnan(high):
        verdict = "inconclusive"
    elif low > 0:
        verdict = "yes"
    elif high < MARGIN_HNS:
        verdict = "no"
    else:
        verdict = "inconclusive"
    n = min(n_a, n_b)
    if n < MIN_SEEDS:
        return _leaning(verdict, f"only {n} seed{'' if n == 1 else 's'}")
    return verdict


def _leaning(verdict: str, few: str) -> str:
    """A verdict on fewer seeds than its rule declares: inconclusive, saying the lean."""
    if verdict == "inconclusive":
        return f"inconclusive ({few})"
    return f"inconclusive ({few}); the numbers lean: {verdict}"


def sensitivity_verdict(low: float, high: float, n: int = SENSITIVITY_SEEDS) -> str:
    """The sensitivity arm's verdict from the 95% interval of mean HNS (4x - one-step) over
    ``n`` paired seeds; fewer than the declared ``SENSITIVITY_SEEDS`` only lean."""
    if math.isnan(low) or math.isnan(high):
        verdict = "inconclusive"
    elif low > MARGIN_HNS or high < -MARGIN_HNS:
        verdict = "sensitive"
    elif low >= -MARGIN_HNS and high <= MARGIN_HNS:
        verdict = "not sensitive"
    else:
        verdict = "inconclusive"
    if n < SENSITIVITY_SEEDS:
        return _leaning(verdict, f"only {n} of {SENSITIVITY_SEEDS} seeds")
    return verdict


# -- judging it on a store --------------------------------------------------------------

# the thesis figure whose panel holds each game's base and one-step runs
GAME_FIGURE = {"pong": "fig5.8", "breakout": "fig5.7", "freeway": "fig5.9"}
OUR_ARMS = ("base", "one-step", "iterative", "shared")
ARM_FIGURE = {"iterative": "fig5.12", "shared": "fig5.13"}  # Breakout and Freeway only


def _runs(results: Store, game: str, arm: str, fig_id: str | None = None) -> MethodRuns | None:
    """The finished quick-profile runs of (game, arm), or None."""
    if fig_id is None:
        spec = resolve(game, arm, "quick")
        return analysis.load_method_runs(results, spec)
    fr = analysis.load_figure_runs(results, experiments.get_figure(fig_id), "quick")
    return fr.runs.get((game, arm))


def final_hns(runs: MethodRuns) -> np.ndarray:
    """Per seed, the HNS of the final evaluation's mean score (NaN: no evaluation)."""
    return hns(runs.env, analysis.final_eval_scores(runs))


def question_lines(results: Store) -> list[str]:
    """The report's section on the project's 100k question (markdown lines)."""
    out = [
        "## The project's question at 100k agent steps (not a claim of the thesis)",
        "",
        f"> {QUESTION}",
        "",
        f"Rule (declared before the runs, `practicecli/thesis/atari100k.py`): {RULE}.",
        "",
    ]
    any_game = False
    for game in GAMES:
        base, one = _runs(results, game, "base"), _runs(results, game, "one-step")
        any_game = any_game or base is not None or one is not None
        if base is None or one is None:
            which = [a for a, r in (("base", base), ("one-step", one)) if r is None]
            out.append(
                f"- {game}: runs missing ({', '.join(which)}); make them with `practice run "
                f"{GAME_FIGURE[game]} --seeds 5 --profile quick`"
            )
            continue
        if int(base.spec.schedule.rl_budget) != BUDGET:
            out.append(f"- {game}: the runs are not at {BUDGET:,} steps; not asked")
            continue
        a, b = final_hns(one), final_hns(base)
        sa, sb, lo, hi = stats.difference_ci(a, b, "mean")
        n_a, n_b = int(np.isfinite(a).sum()), int(np.isfinite(b).sum())
        verdict = question_verdict(lo, hi, n_a, n_b)
        out.append(
            f"- {game}: one-step mean HNS {_f(sa)} ({_seeds(n_a)}), base {_f(sb)} ({_seeds(n_b)}); "
            f"difference 95% CI [{_f(lo)}, {_f(hi)}], margin {MARGIN_HNS} → **{verdict}**"
        )
    if not any_game:
        return [*out[:1], "", "No Atari runs at the quick profile (100k agent steps) here.", ""]
    arm = _runs(results, "breakout", "one-step-practice4x", "arm.practice4x")
    one = _runs(results, "breakout", "one-step")
    if arm is not None and one is not None:
        seeds = [s for s in arm.seeds if s in one.seeds]
        a = final_hns(arm)[[arm.seeds.index(s) for s in seeds]]
        b = final_hns(one)[[one.seeds.index(s) for s in seeds]]
        sa, sb, (lo, hi) = float(np.mean(a)), float(np.mean(b)), stats.bootstrap_ci(a - b)
        n = int(np.isfinite(a - b).sum())
        diff = (
            f"difference 95% CI [{_f(lo)}, {_f(hi)}]"
            if n > 1
            else f"difference {_f(sa - sb)} (one seed, no interval)"
        )
        out += [
            "",
            f"Sensitivity arm (`one-step-practice4x`, rule: {SENSITIVITY_RULE}): "
            f"4x {_f(sa)}, one-step {_f(sb)} over seeds {', '.join(map(str, seeds))}; "
            f"{diff} → **{sensitivity_verdict(lo, hi, n)}**",
        ]
    else:
        out += ["", "Sensitivity arm (`one-step-practice4x`): runs missing."]
    return [*out, "", *anchors_lines(results)]


def _seeds(n: int) -> str:
    return f"{n} seed" if n == 1 else f"{n} seeds"


def _f(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:.3f}"


def _mean_ci(values: np.ndarray) -> tuple[float, float, float, int]:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return (float("nan"), float("nan"), float("nan"), 0)
    lo, hi = stats.bootstrap_ci(v)
    return (float(v.mean()), lo, hi, len(v))


def anchors_lines(results: Store) -> list[str]:
    """Our 100k scores beside the published ones: a markdown table per game (raw score
    and HNS), then the IQM of HNS over the games per arm with a stratified interval."""
    head = ["base", "one-step", "iterative", "shared"]
    ours: dict[str, dict[str, np.ndarray]] = {a: {} for a in head}
    for game in GAMES:
        for arm in head:
            if arm in ARM_FIGURE and game == "pong":
                continue  # iterative and shared are run on Breakout and Freeway only
            runs = _runs(results, game, arm)
            if runs is not None:
                ours[arm][game] = analysis.final_eval_scores(runs)
    cols = ["Random", "Human", "Dopamine DQN (first 250k, training)", *PUBLISHED]
    out = [
        "## Atari 100k: our scores beside published ones",
        "",
        "Ours: the final evaluation after 100,000 agent steps (30 games at ε = 0.05, raw "
        "scores), mean over seeds [95% bootstrap interval] (n seeds); HNS = (score - "
        "random) / (human - random).",
        "",
        "| game | " + " | ".join(cols) + " | " + " | ".join(f"ours: {a}" for a in head) + " |",
        "| --- " * (1 + len(cols) + len(head)) + "|",
    ]
    for game in GAMES:
        cells = [_g(RANDOM[game]), _g(HUMAN[game]), _g(DOPAMINE_DQN_250K[game])]
        cells += [_g(PUBLISHED[m][game][0]) for m in PUBLISHED]
        for arm in head:
            scores = ours[arm].get(game)
            if scores is None:
                cells.append("-")
                continue
            mean, lo, hi, n = _mean_ci(scores)
            norm = f"HNS {float(hns(game, mean)):.3f}"
            if n == 0:
                cells.append("no final evaluation")
            elif n == 1:  # one seed has no interval over seeds
                cells.append(f"{_g(mean)} (one seed, no interval; {norm})")
            else:
                cells.append(f"{_g(mean)} [{_g(lo)}, {_g(hi)}] (n={n}; {norm})")
        out.append(f"| {game} | " + " | ".join(cells) + " |")
    out += [
        "",
        "IQM of HNS over the games each arm was run on (stratified bootstrap, "
        "runs resampled within each game, rliable's method):",
        "",
    ]
    for arm in head:
        games = [g for g in GAMES if g in ours[arm]]
        if not games:
            out.append(f"- {arm}: no runs")
            continue
        n = max(len(ours[arm][g]) for g in games)
        matrix = np.full((n, len(games)), np.nan)
        for j, g in enumerate(games):
            h = hns(g, ours[arm][g])
            matrix[: len(h), j] = h
        point, lo, hi = stats.stratified_iqm_ci(matrix)
        ci = f"[95% CI {_f(lo)}, {_f(hi)}]" if n > 1 else "(one seed per game, no interval)"
        out.append(f"- {arm} ({', '.join(games)}): IQM HNS {_f(point)} {ci}")
    for m in PUBLISHED:
        vals = np.array([[float(hns(g, PUBLISHED[m][g][0])) for g in GAMES]])
        out.append(f"- {m} (published means, the three games): mean HNS {_f(float(vals.mean()))}")
    out += ["", "Sources:", ""] + [f"- {v}" for v in SOURCES.values()] + [""]
    return out


def _g(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:.2f}".rstrip("0").rstrip(".") if v != 0 else "0"
