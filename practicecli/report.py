"""`practice report`: the thesis's claims, our numbers, and a verdict for each."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from practicecli import analysis, experiments, oracle, readings, stats, store
from practicecli.config import resolve
from practicecli.errors import PracticeError
from practicecli.readings import Reading

MIN_SEEDS = 5  # fewer seeds than this: the verdict is inconclusive


@dataclass(frozen=True)
class Claim:
    number: int
    figure: str
    words: str
    metric: str


CLAIMS = [
    Claim(
        1,
        "fig5.5",
        "practice with DQN reaches threshold (dotted line) earlier than base DQN "
        "(Visual Maze 8x8, threshold 0)",
        "episodes until the 10-episode moving average of the return reaches 0 (median over seeds)",
    ),
    Claim(
        2,
        "fig5.8+fig5.9",
        "For Pong and Freeway ... the practice for DQN model reached the "
        "threshold value earlier than the base DQN model",
        "env steps to threshold",
    ),
    Claim(
        3,
        "fig5.7",
        "In Breakout ... its asymptotic performance is very high compared to the baseline",
        "mean return of the last 100 episodes",
    ),
    Claim(
        4,
        "fig5.10",
        "no significant improvement in simple 8x8 Maze (comparable to one-step "
        "practice) ... Iterative practice reaches threshold of 0 after 50 episodes [16x16]",
        "episodes to threshold, maze8 and maze16",
    ),
    Claim(
        5,
        "fig5.12",
        "iterative practice shows slight improvement ... compared to one step "
        "practice and base DQN; in Freeway ... an initial dip",
        "mean return of the last 100 episodes",
    ),
    Claim(
        6,
        "fig5.13",
        "shared experience ... suffers with slow learning initially ... matches "
        "with iterative practice belatedly",
        "return curve and env interactions",
    ),
    Claim(
        7,
        "fig6.1+fig6.2",
        "the activations are identical mostly, except for a few filters",
        "similarity of conv-3 activations (after practice vs after RL training)",
    ),
]


def _fmt(v: float) -> str:
    return "not reached" if math.isinf(v) else f"{v:.0f}"


def _maze_speed_claim(
    results: store.Store, claim: Claim, profile: str | None, reading: Reading
) -> list[str]:
    fig = experiments.get_figure(claim.figure)
    fr = analysis.load_figure_runs(results, fig, profile, reading=reading)
    missing = _missing(fig, fr)
    if missing is not None:
        return missing
    lines = []
    verdicts = []
    seeds_used = set()
    for panel in fig.panels:
        runs = [fr.runs[(panel.env, m)] for m in panel.methods]
        metrics = analysis.compare_methods(runs, threshold=0.0)
        for m in metrics:
            t = m.time_to_threshold
            seeds_used.add(m.seeds)
            median = "not reached" if math.isinf(t.median) else f"{t.median:.0f} episodes"
            greedy = ""
            if m.eval_time_to_threshold is not None:
                g = m.eval_time_to_threshold
                greedy = (
                    f"; greedy evaluation reaches 0 after {_fmt(g.median)} "
                    f"[{_fmt(g.low)}, {_fmt(g.high)}] ({g.reached:.0%} of seeds)"
                )
            lines.append(
                f"- {panel.env} {m.method}: median {median} "
                f"[95% CI {_fmt(t.low)}, {_fmt(t.high)}], {t.reached:.0%} of {m.seeds} seeds "
                f"reached 0; final return {m.final_mean:.1f} "
                f"[{m.final_low:.1f}, {m.final_high:.1f}]{greedy}"
            )
        floor = oracle.oracle_for(fr.runs[(panel.env, panel.methods[0])].spec)
        lines.append(
            f"- {panel.env} oracle (the optimal policy under the same ε and cap): its "
            f"10-episode mean reaches 0 after {_fmt_first(floor.first_threshold_episode)}, "
            "the earliest any method can"
        )
        by = {m.method: m.time_to_threshold for m in metrics}
        if claim.number == 1:
            b, o = by["base"], by["one-step"]
            verdicts.append(
                "supported"
                if o.high < b.low
                else "not supported"
                if o.low > b.high
                else "inconclusive (intervals overlap)"
            )
        elif claim.number == 4:
            it, o = by["iterative"], by["one-step"]
            if panel.env == "maze8":
                overlap = not (it.high < o.low or it.low > o.high)
                verdicts.append(
                    "supported (8x8: comparable)" if overlap else "not supported (8x8: they differ)"
                )
            else:
                faster = it.high < o.low
                verdicts.append(
                    "supported (16x16: iterative faster)"
                    if faster
                    else "inconclusive (16x16: intervals overlap)"
                    if not it.low > o.high
                    else "not supported (16x16: iterative slower)"
                )
    verdict = _caveated("; ".join(verdicts), seeds_used, fr.profile)
    infeasible = _infeasible(claim, reading)
    if infeasible:
        verdict = f"{infeasible}; {verdict}"
    lines.append(
        f"- **Verdict: {verdict}** (profile {fr.profile}, reading {reading.name}, "
        f"{min(seeds_used)} seeds per run)"
    )
    return lines


# The thesis's own maze numbers (at its budgets), which the oracle can rule out:
# (claim, env, episodes by which the 10-episode mean must reach 0, in the thesis's words).
THESIS_MAZE_NUMBERS = [
    (1, "maze8", 300, "both methods reach the optimum within the 300 episodes of Fig. 5.5"),
    (4, "maze16", 50, "iterative reaches 0 after 50 episodes on 16x16"),
]


def _infeasible(claim: Claim, reading: Reading) -> str:
    """'infeasible under reading R (...)' where even the optimal policy, acting under the
    reading's ε at the paper budgets, reaches the threshold later than the thesis says
    a method did; '' otherwise."""
    out = []
    for number, env, episodes, words in THESIS_MAZE_NUMBERS:
        if number != claim.number:
            continue
        first = oracle.oracle_for(resolve(env, "base", "paper", None, reading))
        reached = first.first_threshold_episode
        if reached is None or reached > episodes:
            out.append(
                f"infeasible under reading {reading.name} (the thesis: {words}; the optimal "
                f"policy under this ε first reaches 0 after {_fmt_first(reached)})"
            )
    return "; ".join(out)


def feasible(reading: Reading) -> bool:
    """Whether every thesis maze number is reachable by the oracle under ``reading``."""
    return all(not _infeasible(c, reading) for c in CLAIMS if c.number in (1, 4))


def _fmt_first(episode: int | None) -> str:
    return "never (within the budget)" if episode is None else f"{episode} episodes"


def _missing(fig: experiments.Figure, fr: analysis.FigureRuns) -> list[str] | None:
    if not fr.missing:
        return None
    which = ", ".join(f"{e}/{m}" for e, m in fr.missing)
    return [
        f"- **Verdict: inconclusive** (runs missing: {which}; make them with "
        f"`{analysis.command_for(fig.id, fr.profile)}`)"
    ]


def _caveated(verdict: str, seeds: set[int], profile: str, caveats: Sequence[str] = ()) -> str:
    """The verdict the numbers give, made inconclusive by too few seeds, a shrunk
    profile or the given ``caveats``, with every reason once: "inconclusive (shrunk
    profile `quick`, intervals overlap)", or "inconclusive (only 2 seeds); the numbers
    lean: supported"."""
    caveats = list(caveats)
    if seeds and min(seeds) < MIN_SEEDS:
        caveats.append(f"only {min(seeds)} seeds")
    if profile != "paper":
        caveats.append(f"shrunk profile `{profile}`")
    if not caveats:
        return verdict
    if verdict.startswith("inconclusive (") and verdict.endswith(")") and ";" not in verdict:
        return f"inconclusive ({', '.join(caveats)}, {verdict[len('inconclusive (') : -1]})"
    return f"inconclusive ({', '.join(caveats)}); the numbers lean: {verdict}"


def _order(a_low: float, a_high: float, b_low: float, b_high: float, better: str) -> str:
    """Compare two intervals: a above b, below b, or overlapping."""
    if a_low > b_high:
        return better
    if a_high < b_low:
        return "not supported"
    return "inconclusive (intervals overlap)"


def _early_mean(runs: analysis.MethodRuns, fraction: float = 0.25) -> tuple[float, float, float]:
    """Mean return of the episodes in the first ``fraction`` of the RL steps, over seeds."""
    end = float(runs.episodes["env_step"].max())
    per_seed = []
    for seed in runs.seeds:
        d = runs.episodes[runs.episodes["seed"] == seed]
        early = d[d["env_step"] <= fraction * end]["return"]
        per_seed.append(float(early.mean()) if len(early) else float("nan"))
    arr = np.array(per_seed)
    if np.isnan(arr).all():  # no game ended in the first quarter (smoke runs)
        return float("nan"), float("nan"), float("nan")
    lo, hi = stats.bootstrap_ci(arr)
    return float(np.nanmean(arr)), lo, hi


def _atari_claim(
    results: store.Store, claim: Claim, profile: str | None, reading: Reading
) -> list[str]:
    figs = [experiments.get_figure(f) for f in claim.figure.split("+")]
    lines: list[str] = []
    verdicts: list[str] = []
    seeds: set[int] = set()
    prof = "paper"
    for fig in figs:
        fr = analysis.load_figure_runs(results, fig, profile, reading=reading)
        gone = _missing(fig, fr)
        if gone:
            return gone
        prof = fr.profile
        for panel in fig.panels:
            runs = {m: fr.runs[(panel.env, m)] for m in panel.methods}
            thr = experiments.THRESHOLDS[panel.env]
            metrics = {
                m.method: m for m in analysis.compare_methods(list(runs.values()), threshold=thr)
            }
            for m in metrics.values():
                seeds.add(m.seeds)
                t = m.time_to_threshold
                lines.append(
                    f"- {panel.env} {m.method}: final (last 100 games) {m.final_mean:.1f} "
                    f"[{m.final_low:.1f}, {m.final_high:.1f}]; env steps to {thr:g}: "
                    f"{_fmt(t.median)} [{_fmt(t.low)}, {_fmt(t.high)}], {t.reached:.0%} "
                    f"reached; interactions {m.env_interactions:,.0f}"
                )
            if claim.number == 2:
                ot = metrics["one-step"].time_to_threshold
                bt = metrics["base"].time_to_threshold
                verdicts.append(  # earlier is better: compare the negated step counts
                    f"{panel.env}: " + _order(-ot.high, -ot.low, -bt.high, -bt.low, "supported")
                )
            elif claim.number == 3:
                o, b = metrics["one-step"], metrics["base"]
                verdicts.append(
                    f"{panel.env}: "
                    + _order(o.final_low, o.final_high, b.final_low, b.final_high, "supported")
                )
            elif claim.number == 5:
                it = metrics["iterative"]
                if panel.env == "breakout":
                    parts = [
                        _order(it.final_low, it.final_high, o.final_low, o.final_high, "supported")
                        for o in (metrics["one-step"], metrics["base"])
                    ]
                    verdicts.append(f"breakout: vs one-step {parts[0]}, vs base {parts[1]}")
                else:
                    ei, eil, eih = _early_mean(runs["iterative"])
                    eo, eol, eoh = _early_mean(runs["one-step"])
                    lines.append(
                        f"- {panel.env}: mean return over the first quarter of the steps, "
                        f"iterative {ei:.1f} [{eil:.1f}, {eih:.1f}] vs one-step "
                        f"{eo:.1f} [{eol:.1f}, {eoh:.1f}]"
                    )
                    o = metrics["one-step"]
                    dip = "early dip" if eih < eol else "no clear early dip"
                    match = (
                        "matches one-step at the end"
                        if not (it.final_high < o.final_low or it.final_low > o.final_high)
                        else "differs from one-step at the end"
                    )
                    verdicts.append(f"{panel.env}: {dip}, {match}")
            elif claim.number == 6:
                sh, it = metrics["shared"], metrics["iterative"]
                es, esl, esh = _early_mean(runs["shared"])
                ei, eil, eih = _early_mean(runs["iterative"])
                lines.append(
                    f"- {panel.env}: first quarter, shared {es:.1f} [{esl:.1f}, {esh:.1f}] vs "
                    f"iterative {ei:.1f} [{eil:.1f}, {eih:.1f}]"
                )
                slower = "slower at first" if esh < eil else "not clearly slower at first"
                match = (
                    "matches iterative at the end"
                    if not (sh.final_high < it.final_low or sh.final_low > it.final_high)
                    else "differs from iterative at the end"
                )
                fewer = (
                    "with fewer interactions"
                    if sh.env_interactions < it.env_interactions
                    else "without fewer interactions"
                )
                verdicts.append(f"{panel.env}: {slower}, {match}, {fewer}")
    return [
        *lines,
        f"- **Verdict: {_caveated('; '.join(verdicts), seeds, prof)}** "
        f"(profile {prof}, {min(seeds)} seeds per run)",
    ]


SAME_CORR = 0.9  # a conv-3 filter whose activations correlate this much: "identical"
MOSTLY = 0.75  # "mostly identical, except a few filters": this share of the 64 or more


def _activation_claim(
    results: store.Store, claim: Claim, profile: str | None, reading: Reading
) -> list[str]:
    lines: list[str] = []
    verdicts: list[str] = []
    prof = "paper"
    for fid in claim.figure.split("+"):
        fig = experiments.get_figure(fid)
        fr = analysis.load_figure_runs(results, fig, profile, seeds=[0], reading=reading)
        gone = _missing(fig, fr)
        if gone:
            lines.append(f"- {fid}: " + gone[0].removeprefix("- **Verdict: inconclusive** "))
            continue
        prof = fr.profile
        panel = fig.panels[0]
        runs = fr.runs[(panel.env, panel.methods[0])]
        act = analysis.activations(runs.run_dirs[0], runs.spec, seed=0)
        corr = act.conv3_correlation
        share = float(np.mean(corr >= SAME_CORR))
        lines.append(
            f"- {panel.env} ({fid}): conv-3 filter i vs filter i over {act.batch} states: "
            f"correlation median {np.median(corr):.2f}, {share:.0%} of 64 filters >= "
            f"{SAME_CORR}; linear CKA "
            + ", ".join(
                f"{k} {v:.3f} (untrained baseline {act.cka_random[k]:.3f})"
                for k, v in act.cka.items()
            )
        )
        verdicts.append(
            f"{panel.env}: "
            + ("supported" if share >= MOSTLY else "not supported")
            + f" ({share:.0%} of conv-3 filters correlate >= {SAME_CORR}; needs {MOSTLY:.0%})"
        )
    if not verdicts:
        return [*lines, "- **Verdict: inconclusive** (no runs for either figure)"]
    partial = ["one of the two figures only"] if len(verdicts) < 2 else []
    verdict = _caveated("; ".join(verdicts), set(), prof, partial)  # seed 0 by design
    return [*lines, f"- **Verdict: {verdict}** (profile {prof}, seed 0)"]


def build_report(
    results: store.Store, profile: str | None = None, reading: Reading | None = None
) -> str:
    r = readings.get(reading)
    out = [
        "# Does the thesis hold up?",
        "",
        "Each claim in the thesis's words, the metric we use, our numbers with 95% "
        "bootstrap intervals over seeds, and a verdict.",
        "",
        f"Reading of the open maze settings: `{r.name}` ({r.describe_overrides()}; "
        "`practice readings`). Runs of other readings are not used.",
        "",
    ]
    any_runs = results.runs.is_dir() and bool(results.manifests())
    if not any_runs:
        raise PracticeError(
            f"no runs in {results.root}; make them with `practice run fig5.5 fig5.10 --seeds 5 "
            f"--profile quick`"
        )
    for claim in CLAIMS:
        out += [
            f"## Claim {claim.number} ({claim.figure})",
            "",
            f"> {claim.words}",
            "",
            f"Metric: {claim.metric}.",
            "",
        ]
        handler = (
            _maze_speed_claim
            if claim.number in (1, 4)
            else _activation_claim
            if claim.number == 7
            else _atari_claim
        )
        try:
            out += handler(results, claim, profile, r)
        except PracticeError as exc:
            out += [f"- **Verdict: inconclusive** ({exc})"]
        out.append("")
    return "\n".join(out)
