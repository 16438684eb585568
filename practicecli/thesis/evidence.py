"""The readings study's evidence tables (docs/readings.md), from the runs in a store.

Per reading and method, on one maze at one profile: the seeds that end above the
threshold (mean return of the last 10% of the budget >= 0, the rule declared before the
runs), time to threshold beside the oracle's floor, collapses (a seed whose 10-episode
mean reached the threshold and ends below it) and TD-loss spikes in the step logs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

from practicecli.results import stats as st
from practicecli.results.markdown import table as markdown_table
from practicecli.results.store import Store
from practicecli.specs import readings
from practicecli.specs.profiles import resolve
from practicecli.thesis import analysis, oracle

SPIKE = 10.0  # a logged TD-loss mean above this many times the run's median: a spike


@dataclass(frozen=True)
class Arm:
    """One row of the table: a reading, a method, and any extra ``--set``."""

    reading: str
    method: str
    overrides: tuple[tuple[str, str], ...] = ()

    @property
    def label(self) -> str:
        extra = ", ".join(f"{k}={v}" for k, v in self.overrides)
        return f"{self.reading} + {extra}" if extra else self.reading


LEARNING_ARMS = [Arm(r, m) for r in readings.READINGS for m in ("base", "one-step")]
ITERATIVE_ARMS = [
    Arm("literal", "iterative"),
    Arm("freeze-after-first-rl", "iterative"),
    Arm("literal", "iterative", (("practice.iteration_steps", "0"),)),
    Arm("literal", "iterative", (("schedule.iteration_frozen", ""),)),  # no conv lock
]


@dataclass(frozen=True)
class ArmResult:
    arm: Arm
    seeds: int
    learned: int  # seeds ending above the threshold
    times: list[float]  # per seed, episodes to threshold (inf: never)
    oracle_floor: int | None
    collapses: int
    spikes: int  # logged TD-loss means > SPIKE x the run's median, all seeds
    finals: list[float]


def arm_result(
    results: Store, arm: Arm, env: str, profile: str, first: int | None = None
) -> ArmResult | None:
    """The arm's row from the store's finished runs (only seeds below ``first`` if set)."""
    spec = resolve(env, arm.method, profile, dict(arm.overrides), arm.reading)
    runs = analysis.load_method_runs(results, spec, None if first is None else list(range(first)))
    if runs is None:
        return None
    threshold = 0.0
    scores = analysis.per_seed_scores(runs, threshold)
    collapses = 0
    spikes = 0
    for seed in runs.seeds:
        d = runs.episodes[runs.episodes["seed"] == seed].sort_values("episode")
        smooth = st.moving_average(
            d["return"].to_numpy(dtype=float), analysis.MAZE_THRESHOLD_WINDOW
        )
        reached = bool(np.nanmax(smooth) >= threshold) if np.isfinite(smooth).any() else False
        tail = max(1, round(0.1 * len(d)))
        if reached and float(d["return"].to_numpy()[-tail:].mean()) < threshold:
            collapses += 1
        steps = runs.run_dirs[seed].steps()
        loss = steps[steps["kind"] == "rl"]["loss"].to_numpy(dtype=float)
        if len(loss):
            spikes += int(np.sum(loss > SPIKE * np.median(loss)))
    return ArmResult(
        arm=arm,
        seeds=len(runs.seeds),
        learned=int(np.sum(scores["final"] >= threshold)),
        times=[float(t) for t in scores["time"]],
        oracle_floor=oracle.oracle_for(spec).first_threshold_episode,
        collapses=collapses,
        spikes=spikes,
        finals=[float(f) for f in scores["final"]],
    )


def detectable_difference(n: int, alpha: float = 0.05) -> int:
    """The smallest difference in learning seeds (out of n per reading) that Fisher's
    exact test calls significant at ``alpha`` whatever the counts (two-sided)."""
    for diff in range(1, n + 1):
        worst = max(
            sps.fisher_exact([[a, n - a], [a - diff, n - a + diff]])[1] for a in range(diff, n + 1)
        )
        if worst < alpha:
            return diff
    return n + 1


def markdown(rows: list[ArmResult]) -> str:
    def fmt_time(t: float) -> str:
        return "never" if np.isinf(t) else f"{t:.0f}"

    headers = [
        "reading", "method", "seeds", "end above 0", "episodes to 0, per seed",
        "oracle floor", "collapses", "TD-loss spikes", "final return, per seed",
    ]  # fmt: skip
    body = [
        [
            f"`{r.arm.label}`",
            r.arm.method,
            r.seeds,
            f"**{r.learned}/{r.seeds}**",
            ", ".join(fmt_time(t) for t in r.times),
            "never" if r.oracle_floor is None else r.oracle_floor,
            r.collapses,
            r.spikes,
            ", ".join(f"{f:.0f}" for f in r.finals),
        ]
        for r in rows
    ]
    return markdown_table(headers, body)


def tables(results: Store, env: str = "maze8", profile: str = "quick") -> str:
    """Both tables of the study, in markdown, for what the store holds."""
    out = []
    for title, arms in (("Learning", LEARNING_ARMS), ("Iterative", ITERATIVE_ARMS)):
        rows = [r for a in arms if (r := arm_result(results, a, env, profile)) is not None]
        if rows:
            out.append(f"**{title}, {env}, profile {profile}**\n\n" + markdown(rows))
    seeds = max((r.seeds for a in LEARNING_ARMS if (r := arm_result(results, a, env, profile))),
                default=0)  # fmt: skip
    if seeds:
        diff = detectable_difference(seeds)
        out.append(
            f"With {seeds} seeds per reading, Fisher's exact test (two-sided, 0.05) calls a "
            + (
                f"difference in learning seeds significant only from {diff} of {seeds} on."
                if diff <= seeds
                else "difference in learning seeds significant never: too few seeds."
            )
        )
    if out:
        out.append("\n" + decision(results, env, profile))
    return "\n".join(out) or f"no study runs in {results.root} ({env}, profile {profile})\n"


SEEDS_NEEDED = 8  # base seeds per feasible reading before the rule may decide


def decide(
    feasible: dict[str, bool], learned: dict[str, int], seeds: dict[str, int], needed: int
) -> tuple[str | None, str]:
    """(the default reading by ``readings.choose_default``, or None while a feasible
    reading has fewer than ``needed`` finished base seeds; the reason in words)."""
    ok = [n for n, f in feasible.items() if f]
    short = [f"{n} ({seeds.get(n, 0)} of {needed})" for n in ok if seeds.get(n, 0) < needed]
    if short:
        return None, "not yet: too few finished base seeds under " + ", ".join(short)
    # the rule counts the first ``needed`` seeds' outcomes only (the declared design)
    chosen = readings.choose_default(feasible, {n: learned[n] for n in ok})
    counts = ", ".join(f"{n} {learned[n]}/{seeds[n]}" for n in ok) or "none feasible"
    return chosen, f"base seeds ending above 0 among the feasible readings: {counts}"


def decision(results: Store, env: str = "maze8", profile: str = "quick") -> str:
    """The declared rule applied to the store's base runs, in one paragraph."""
    from practicecli.thesis import report

    feasible = {name: report.feasible(r) for name, r in readings.READINGS.items()}
    learned, seeds = {}, {}
    for name, ok in feasible.items():
        if not ok:
            continue
        r = arm_result(results, Arm(name, "base"), env, profile, first=SEEDS_NEEDED)
        learned[name], seeds[name] = (r.learned, r.seeds) if r else (0, 0)
    chosen, why = decide(feasible, learned, seeds, SEEDS_NEEDED)
    if chosen is None:
        return f"Decision by the declared rule: {why}.\n"
    return f"Decision by the declared rule: **{chosen}** ({why}).\n"
