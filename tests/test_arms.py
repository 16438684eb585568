"""The report's section on the attribution arm (`one-step-locked`) and the note claim 4
gets from it, on hand-made stores: its declared rule applied, too few seeds, no runs."""

from __future__ import annotations

import numpy as np

from practicecli.thesis import arms, report
from tests.test_report import maze, write_run


def test_attribution_arm_on_hand_made_runs_says_the_lock(results):
    # the locked one-step and iterative reach 0 together, well before one-step
    for arm, switches in (
        ("one-step-locked", [15, 16, 17, 18, 19]),
        ("iterative", [15, 16, 17, 18, 19]),
        ("one-step", [40, 41, 42, 43, 44]),
        ("base", [40, 41, 42, 43, 44]),
    ):
        maze(results, "maze8", arm, switches, reading="eps-per-step")
    for arm in ("base", "one-step", "iterative"):  # claim 4's 16x16 panel
        maze(results, "maze16", arm, [50, 51, 52, 53, 54], reading="eps-per-step")
    text = report.build_report(results)
    section = text[text.index("## The attribution arm") :].split("\n## ")[0]
    assert "- **Attribution: the lock**" in section
    # a seed switching up at episode k first has ten +10 games in its window at episode
    # k + 10 (1-based): medians 17 + 10 = 27 and 42 + 10 = 52
    assert "one-step-locked median 27.0, one-step 52.0" in section
    assert "→ less (one-step-locked vs one-step): **supported**" in section
    assert "→ equal (iterative vs one-step-locked): **supported**" in section
    assert "→ less (iterative vs one-step-locked): **inconclusive**" in section
    claim4 = text[text.index("## Claim 4") :].split("\n## ")[0]
    assert "(the attribution arm, `one-step-locked`, see its section): **the lock**" in claim4


def test_fewer_than_five_seeds_leans_and_says_how_many(results):
    for arm, switch in (("one-step-locked", 15), ("iterative", 15), ("one-step", 40)):
        for seed in range(3):  # seeds 0-2 only
            ret = np.where(np.arange(300) < switch + seed, -100.0, 10.0)
            write_run(results, "maze8", arm, seed, ret, np.where(ret < 0, 100, 10), "eps-per-step")
    verdict, lines = arms.attribution_judged(results)
    # L and E hold (15-17 against 40-42, equal within 30): the rule says the lock, but 3 < 5
    assert verdict == "inconclusive (only 3 seeds); the numbers lean: the lock"
    assert [ln[:2] for ln in lines] == ["L:", "E:", "I:", "ma"]  # L, E, I, then "made on"
    assert lines[-1].startswith("made on: ")


def test_without_the_arms_runs_the_section_says_how_to_make_them(results):
    maze(results, "maze8", "one-step", [40, 41, 42, 43, 44], reading="eps-per-step")
    maze(results, "maze8", "iterative", [15, 16, 17, 18, 19], reading="eps-per-step")
    for arm in ("base", "one-step", "iterative"):  # claim 4's 16x16 panel
        maze(results, "maze16", arm, [50, 51, 52, 53, 54], reading="eps-per-step")
    assert arms.attribution_judged(results) is None
    section = arms.attribution_lines(results)
    assert section[0] == "## The attribution arm on 8x8 (the project's, not a claim of the thesis)"
    assert "`practice run arm.locked --method one-step-locked --seeds 5`" in section[-2]
    text = report.build_report(results)
    claim4 = text[text.index("## Claim 4") :].split("\n## ")[0]
    assert "the attribution arm (`one-step-locked`, at the paper profile), is not judged" in claim4
