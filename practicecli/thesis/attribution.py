"""The attribution arm (the project's, not the thesis's), declared before its runs.

On the 8x8 maze at the paper profile, iterative reaches the threshold after 15-19
episodes on all 5 seeds, one-step after a median of 39; but every iterative seed gets
there inside its first 20-episode RL spell, before any short practice, with the same
initial practice as one-step. What differs then is that iterative's conv layers are
locked after the transfer and one-step's are fine-tuned. The arm ``one-step-locked``
(``variants.py``) is one-step with that lock and no short practices, 5 seeds.

**Rule.** Per seed, the episodes to the threshold (claim 1's metric: the first episode
at which the 10-episode mean reaches 0; never = later than any time), the median over
seeds, and the 95% bootstrap interval of the difference of medians, judged as the
report judges a comparison (``judging.judge``, margin ±10% of the 300-episode budget,
30 episodes, for "equal"):

- L: ``one-step-locked`` less than ``one-step`` (the lock alone is faster);
- E: ``iterative`` equal to ``one-step-locked`` (within the margin);
- I: ``iterative`` less than ``one-step-locked`` (the iterations add to the lock).

The gain is attributed to **the lock** if L and E are supported; to **the iterations**
if I is supported and L is not; to **both** if L and I are supported; otherwise it is
**not attributed** (inconclusive). Fewer than 5 seeds of any of the three: inconclusive,
saying which way the numbers lean.
"""

from __future__ import annotations

from practicecli.thesis.claims import Comparison

ENV = "maze8"
PROFILE = "paper"
C = Comparison
LOCK = C(ENV, "time", "one-step-locked", "less", "one-step")
SAME = C(ENV, "time", "iterative", "equal", "one-step-locked")
ITER = C(ENV, "time", "iterative", "less", "one-step-locked")
RULE = (
    "maze8 at paper, episodes to 0 (median over seeds, 95% bootstrap interval of the "
    "difference): L = one-step-locked < one-step, E = iterative ≈ one-step-locked (±30 "
    "episodes), I = iterative < one-step-locked; the lock if L and E are supported, the "
    "iterations if I is and L is not, both if L and I are, else not attributed"
)


FIGURE = "arm.locked"  # its three arms on one panel
QUESTION = "Is iterative's 8x8 gain over one-step the lock of its conv layers or its iterations?"


def attribute(lock: str, same: str, iterations: str) -> str:
    """The attribution from the three comparisons' verdicts."""
    if lock == "supported" and iterations == "supported":
        return "both"
    if lock == "supported" and same == "supported":
        return "the lock"
    if iterations == "supported" and lock != "supported":
        return "the iterations"
    return "not attributed"
