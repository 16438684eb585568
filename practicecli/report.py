"""`practice report`: the thesis's claims, our numbers, and a verdict for each."""

from __future__ import annotations

import math
from dataclasses import dataclass

from practicecli import analysis, experiments, store
from practicecli.errors import PracticeError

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
        "fig5.8",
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
        "fig6.1",
        "the activations are identical mostly, except for a few filters",
        "similarity of conv-3 activations (after practice vs after RL training)",
    ),
]


def _fmt(v: float) -> str:
    return "not reached" if math.isinf(v) else f"{v:.0f}"


def _maze_speed_claim(results: store.Store, claim: Claim, profile: str | None) -> list[str]:
    fig = experiments.get_figure(claim.figure)
    fr = analysis.load_figure_runs(results, fig, profile)
    if fr.missing:
        which = ", ".join(f"{e}/{m}" for e, m in fr.missing)
        return [
            f"- **Verdict: inconclusive** (runs missing: {which}; make them with "
            f"`{analysis.command_for(fig.id, fr.profile)}`)"
        ]
    lines = []
    verdicts = []
    seeds_used = set()
    for panel in fig.panels:
        runs = [fr.runs[(panel.env, m)] for m in panel.methods]
        metrics = analysis.compare_methods(runs, threshold=0.0)
        for m in metrics:
            t = m.time_to_threshold
            seeds_used.add(m.seeds)
            lines.append(
                f"- {panel.env} {m.method}: {_fmt(t.median)} episodes "
                f"[95% CI {_fmt(t.low)}, {_fmt(t.high)}], {t.reached:.0%} of {m.seeds} seeds "
                f"reached 0; final return {m.final_mean:.1f} "
                f"[{m.final_low:.1f}, {m.final_high:.1f}]"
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
    verdict = "; ".join(verdicts)
    caveats = []
    if min(seeds_used) < MIN_SEEDS:
        caveats.append(f"only {min(seeds_used)} seeds")
    if fr.profile != "paper":
        caveats.append(f"shrunk profile `{fr.profile}`")
    if caveats:
        verdict = f"inconclusive ({', '.join(caveats)}); the numbers lean: {verdict}"
    lines.append(f"- **Verdict: {verdict}** (profile {fr.profile}, seeds {sorted(seeds_used)})")
    return lines


def build_report(results: store.Store, profile: str | None = None) -> str:
    out = [
        "# Does the thesis hold up?",
        "",
        "Each claim in the thesis's words, the metric we use, our numbers with 95% "
        "bootstrap intervals over seeds, and a verdict.",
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
        if claim.number in (1, 4):
            try:
                out += _maze_speed_claim(results, claim, profile)
            except PracticeError as exc:
                out += [f"- **Verdict: inconclusive** ({exc})"]
        else:
            fig = experiments.get_figure(claim.figure)
            need = ", ".join(f"{e}/{m}" for e, m in fig.run_keys())
            out += [
                f"- **Verdict: inconclusive** (runs missing: {need}; they need the Atari "
                f"environments or the activation analysis, not in this version)"
            ]
        out.append("")
    return "\n".join(out)
