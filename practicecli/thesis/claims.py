"""The thesis's claims and their verdict rules, as data: declared before the runs they
judge and printed in the report (``practicecli.thesis.report`` judges them).

A claim is a list of comparisons ``a RELATION b`` of one per-seed metric on one
environment; claim 7 (the activations) has its own rule, ``CLAIM7_RULE``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

MIN_SEEDS = 5  # fewer seeds than this: the verdict is inconclusive
MARGIN = 0.10  # "equal": within 10% of the budget (times) or of the return range
EARLY = 0.25  # "at first": the episodes ending in the first 25% of the RL budget
LATE = 0.10  # "convergence level": the episodes ending in the last 10% of the budget
MOSTLY = 0.75  # claim 7, "identical mostly": this share of the live conv-3 filters

Metric = Literal["time", "final", "early", "convergence", "interactions"]
Relation = Literal["less", "greater", "equal"]

METRIC_WORDS = {
    "time": "time to threshold (median over seeds; a seed that never reaches it counts "
    "as later than any that does)",
    "final": "final return (mean over seeds of the last 10% of the episodes on the maze, "
    "the last 100 episodes on Atari)",
    "early": f"early return (mean return of the episodes ending in the first "
    f"{EARLY:.0%} of the RL budget)",
    "convergence": f"convergence level (mean return of the episodes ending in the last "
    f"{LATE:.0%} of the RL budget)",
    "interactions": "environment interactions (RL steps plus practice collection)",
}


@dataclass(frozen=True)
class Comparison:
    """``a RELATION b`` on one environment's per-seed ``metric``."""

    env: str
    metric: Metric
    a: str
    relation: Relation
    b: str

    def rule(self) -> str:
        rel = {"less": "<", "greater": ">", "equal": "≈"}[self.relation]
        margin = ""
        if self.relation == "equal":
            unit = "the RL budget" if self.metric == "time" else "the return range"
            margin = f" (difference within ±{MARGIN:.0%} of {unit})"
        return f"{self.env}: {self.metric} of {self.a} {rel} {self.b}{margin}"


@dataclass(frozen=True)
class Claim:
    number: int
    figure: str  # figure ids joined by '+'
    words: str
    comparisons: tuple[Comparison, ...] = ()  # claim 7 has its own rule
    # what judges it: its comparisons, or the activations of the practice and Q networks
    judged_by: Literal["comparisons", "activations"] = "comparisons"
    # (env, methods) whose convergence levels the report prints (the figure's dotted lines)
    convergence_levels: tuple[str, tuple[str, ...]] | None = None
    # Declared before the runs that reach it: the seeds (0..N-1) whose verdict, under the
    # unchanged rule and the default reading, is the claim's final one; fewer seeds give
    # a provisional verdict, and no verdict short of N is final, however it leans.
    final_seeds: int | None = None


C = Comparison
CLAIMS = [
    Claim(
        1,
        "fig5.5",
        "practice with DQN reaches threshold (dotted line) earlier than base DQN "
        "(Visual Maze 8x8, threshold 0)",
        (C("maze8", "time", "one-step", "less", "base"),),
        final_seeds=10,  # issue 38, declared before seeds 5-9 of base and one-step at paper
    ),
    Claim(
        2,
        "fig5.8+fig5.9",
        "For Pong and Freeway ... the practice for DQN model reached the threshold value "
        "earlier than the base DQN model",
        (
            C("pong", "time", "one-step", "less", "base"),
            C("freeway", "time", "one-step", "less", "base"),
        ),
    ),
    Claim(
        3,
        "fig5.7",
        "In Breakout ... its asymptotic performance is very high compared to the baseline "
        "(the two dotted lines: the convergence levels of base DQN and of practice DQN)",
        (C("breakout", "convergence", "one-step", "greater", "base"),),
        convergence_levels=("breakout", ("base", "one-step")),
    ),
    Claim(
        4,
        "fig5.10",
        "no significant improvement in simple 8x8 Maze (comparable to one-step practice) "
        "... Iterative practice reaches threshold of 0 after 50 episodes [16x16], which is "
        "much earlier than the other two methods",
        (
            C("maze8", "time", "iterative", "equal", "one-step"),
            C("maze16", "time", "iterative", "less", "one-step"),
            C("maze16", "time", "iterative", "less", "base"),
        ),
    ),
    Claim(
        5,
        "fig5.12",
        "iterative practice shows slight improvement ... compared to one step practice and "
        "base DQN [Breakout]; in Freeway ... an initial dip, then it matches one-step",
        (
            C("breakout", "final", "iterative", "greater", "one-step"),
            C("breakout", "final", "iterative", "greater", "base"),
            C("freeway", "early", "iterative", "less", "one-step"),
            C("freeway", "final", "iterative", "equal", "one-step"),
        ),
    ),
    Claim(
        6,
        "fig5.13",
        "shared experience ... suffers with slow learning initially ... matches with "
        "iterative practice belatedly, with fewer environment interactions",
        tuple(
            c
            for env in ("breakout", "freeway")
            for c in (
                C(env, "early", "shared", "less", "iterative"),
                C(env, "final", "shared", "equal", "iterative"),
                C(env, "interactions", "shared", "less", "iterative"),
            )
        ),
    ),
    Claim(
        7,
        "fig6.1+fig6.2",
        "the activations are identical mostly, except for a few filters",
        judged_by="activations",
    ),
]

CLAIM7_RULE = (
    f"per seed, the share of live conv-3 filters whose activations over the states correlate "
    f">= 0.9 between the practice network after practice and the Q network after RL "
    f"(each filter's mean map subtracted, filters dead in both excluded); supported if the "
    f"95% interval of the mean share over seeds lies at or above {MOSTLY:.0%}, not supported "
    "if below, else inconclusive"
)

# The thesis's own maze numbers (at its budgets), which the oracle can rule out:
# (claim, env, episodes by which the 10-episode mean must reach 0, in the thesis's words).
THESIS_MAZE_NUMBERS = [
    (1, "maze8", 300, "both methods reach the optimum within the 300 episodes of Fig. 5.5"),
    (4, "maze16", 50, "iterative reaches 0 after 50 episodes on 16x16"),
]


# -- what the report says about a claim --------------------------------------------------


CATEGORIES = ("supported", "not supported", "inconclusive", "infeasible")


@dataclass(frozen=True)
class Verdict:
    """A claim's verdict as data; ``str`` gives the report's words, and nothing reads a
    verdict back out of them.

    ``category`` is what the summary counts (``CATEGORIES``). An inconclusive verdict
    has ``caveats``, the reasons it is inconclusive whatever the numbers say (too few
    seeds, a shrunk profile, runs missing), and ``lean``, what the numbers said under
    them. ``parts``: one verdict per environment (claim 7, one per figure judged), the
    category their combination. ``infeasible``: why even the optimal policy cannot do
    what the thesis says (each "under reading R (...)"), with the verdict of the
    numbers as ``lean``."""

    category: str
    caveats: tuple[str, ...] = ()
    lean: Verdict | None = None
    parts: tuple[tuple[str, str], ...] = ()  # (environment, category)
    infeasible: tuple[str, ...] = ()
    runs_missing: bool = False  # inconclusive because the rule's runs are not in the store
    runs_found: bool = False  # with runs_missing: some of the rule's runs are there

    def __str__(self) -> str:
        if self.infeasible:
            return "; ".join(f"infeasible {n}" for n in self.infeasible) + f"; {self.lean}"
        if self.caveats:
            head = f"inconclusive ({', '.join(self.caveats)})"
            return head if self.lean is None else f"{head}; the numbers lean: {self.lean}"
        if self.parts:
            return "; ".join(f"{env}: {v}" for env, v in self.parts)
        return self.category

    def reason(self) -> str:
        """The words after the category (the HTML table's why): the caveats, or what the
        numbers lean to; '' for a bare category."""
        if self.infeasible:
            first, *rest = self.infeasible
            return "; ".join([first, *(f"infeasible {n}" for n in rest)]) + f"; {self.lean}"
        if self.caveats:
            if self.lean is None:
                return ", ".join(self.caveats)
            return f"({', '.join(self.caveats)}); the numbers lean: {self.lean}"
        return str(self) if self.parts else ""


@dataclass
class Outcome:
    """What the report says about one claim: the numbers (markdown bullets) and the
    verdict, with what it rests on (profile, reading, seeds)."""

    details: list[str]
    verdict: Verdict
    context: str = ""  # "profile paper, reading careful, 5 seeds per run"

    def lines(self) -> list[str]:
        tail = f" ({self.context})" if self.context else ""
        return [*self.details, f"- **Verdict: {self.verdict}**{tail}"]


@dataclass
class ClaimResult:
    claim: Claim
    metrics: str  # the metrics' definitions, one sentence
    rule: str
    outcome: Outcome

    @property
    def verdict(self) -> Verdict:
        return self.outcome.verdict

    @property
    def category(self) -> str:
        """supported, not supported, inconclusive or infeasible (the summary's column)."""
        return self.outcome.verdict.category
