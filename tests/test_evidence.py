"""The readings study's design: how many seeds a difference needs, and the declared rule
that decides only with enough seeds."""

from __future__ import annotations

import torch

CPU = torch.device("cpu")


def test_the_seed_count_that_a_difference_in_learning_seeds_needs():
    from practicecli.thesis.evidence import detectable_difference

    # 8 seeds each: 5 vs 0 (p 0.026), 6 vs 1, 7 vs 2 (0.041), 8 vs 3 (0.026) are all
    # significant; 4 vs 0 and 8 vs 4 (p 0.077) are not
    assert detectable_difference(8) == 5
    assert detectable_difference(2) == 3  # none possible


def test_the_study_decides_only_with_enough_seeds_and_by_the_declared_rule():
    from practicecli.thesis.evidence import decide

    feasible = {"literal": False, "eps-per-step": True, "careful": True}
    chosen, why = decide(feasible, {"eps-per-step": 3, "careful": 3}, {"eps-per-step": 8,
                         "careful": 7}, 8)  # fmt: skip
    assert chosen is None and why == "not yet: too few finished base seeds under careful (7 of 8)"
    # a tie goes to the reading with fewer overrides (eps-per-step: 2, careful: 6)
    chosen, _ = decide(feasible, {"eps-per-step": 3, "careful": 3}, {"eps-per-step": 8,
                       "careful": 8}, 8)  # fmt: skip
    assert chosen == "eps-per-step"
    chosen, why = decide(feasible, {"eps-per-step": 3, "careful": 4}, {"eps-per-step": 8,
                         "careful": 8}, 8)  # fmt: skip
    assert chosen == "careful"
    assert why == (
        "base seeds ending above 0 among the feasible readings: eps-per-step 3/8, careful 4/8"
    )
    assert decide({"literal": False}, {}, {}, 8)[0] == "literal"  # nothing feasible
