"""Issue 38's additions to the report, on hand-made stores: every verdict under every
reading (markdown and HTML) where two readings disagree, claim 1's declared final seed
count, and the secondary 'stays above' metric (the attribution arm: test_arms.py)."""

from __future__ import annotations

import json
import math

import numpy as np

from practicecli.look import html_report
from practicecli.results import stats
from practicecli.specs import readings
from practicecli.thesis import report
from tests.test_report import maze, write_run


def test_first_stay_by_hand():
    x = np.arange(1, 8)
    # reaches 0 at x=2, falls back at x=4, stays from x=5 on
    y = np.array([np.nan, 0.0, 3.0, -1.0, 0.0, 2.0, 5.0])
    assert stats.first_crossing(x, y, 0.0) == 2.0
    assert stats.first_stay(x, y, 0.0) == 5.0
    assert stats.first_stay(x, np.array([1.0, 1, 1, 1, 1, 1, -1]), 0.0) == math.inf  # ends below
    assert stats.first_stay(x, np.full(7, 4.0), 0.0) == 1.0  # above throughout


def test_every_verdict_under_every_reading_where_two_readings_disagree(results):
    # default reading (eps-per-step): one-step later than base -> claim 1 not supported
    maze(results, "maze8", "one-step", [100, 101, 102, 103, 104], reading="eps-per-step")
    maze(results, "maze8", "base", [30, 31, 32, 33, 34], reading="eps-per-step")
    # literal: one-step earlier -> supported
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34], reading="literal")
    maze(results, "maze8", "base", [100, 101, 102, 103, 104], reading="literal")
    text = report.build_report(results)
    table = text[text.index("## Every verdict under every reading") :].split("\n## ")[0]
    assert "| claim | `eps-per-step` (headline) | `literal` |" in table
    assert "| 1 (fig5.5) | not supported | supported |" in table
    assert "| 2 (fig5.8, fig5.9) | - | - |" in table  # no Atari runs under either
    # the headline sections stay the default reading's
    assert "- **Verdict: not supported** (profile paper, reading eps-per-step" in text
    # every heading after the title stands after a blank line, the project's sections too
    lines = text.split("\n")
    heads = [i for i, ln in enumerate(lines) if ln.startswith("## ")]
    assert len(heads) >= 10 and all(lines[i - 1] == "" for i in heads), [
        lines[i - 1 : i + 1] for i in heads if lines[i - 1]
    ]
    # asked for literal, the headline is literal and the default's column comes second
    lit = report.build_report(results, reading=readings.get("literal"))
    assert "| claim | `literal` (headline) | `eps-per-step` |" in lit
    assert "| 1 (fig5.5) | supported | not supported |" in lit
    page = html_report.render(results, machine={"cpu": "test"})
    by = page[page.index('id="by-reading"') :].split("</table>")[0]
    assert "eps-per-step (headline)" in by and "<td>1 (fig5.5)</td>" in by
    assert by.index("not supported") < by.index(">supported<")


def test_a_reading_with_some_of_a_claims_runs_says_runs_missing_not_dash(results):
    maze(results, "maze8", "one-step", [100, 101, 102, 103, 104], reading="eps-per-step")
    maze(results, "maze8", "base", [30, 31, 32, 33, 34], reading="eps-per-step")
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34], reading="literal")  # no base
    text = report.build_report(results)
    table = text[text.index("## Every verdict under every reading") :].split("\n## ")[0]
    assert "| 1 (fig5.5) | not supported | runs missing |" in table
    # claim 4 compares maze8 one-step with iterative: one of them there, in both readings
    assert "| 4 (fig5.10) | runs missing | runs missing |" in table
    assert "| 3 (fig5.7) | - | - |" in table  # none of its runs, in either
    page = html_report.render(results, machine={"cpu": "test"})
    by = page[page.index('id="by-reading"') :].split("</table>")[0]
    assert "<td>runs missing</td>" in by and "runs missing: some of its rule" in by


def test_one_reading_only_gives_no_table(results):
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34], reading="eps-per-step")
    maze(results, "maze8", "base", [100, 101, 102, 103, 104], reading="eps-per-step")
    assert "## Every verdict under every reading" not in report.build_report(results)


def test_claim1_is_provisional_until_its_ten_declared_seeds(results):
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34], reading="eps-per-step")
    maze(results, "maze8", "base", [100, 101, 102, 103, 104], reading="eps-per-step")
    claim1 = report.assess(results)[0]
    assert str(claim1.verdict) == "supported"  # the rule is unchanged
    assert claim1.outcome.context.endswith(
        "provisional: 5 of the 10 seeds declared for its final verdict"
    )

    def more(arm: str, switch_at: int) -> None:
        for seed in range(5, 10):
            ret = np.where(np.arange(300) < switch_at + seed, -100.0, 10.0)
            write_run(results, "maze8", arm, seed, ret, np.where(ret < 0, 100, 10), "eps-per-step")

    more("base", 100)  # base has its 10 seeds first: the context names the arm that has more
    claim1 = report.assess(results)[0]
    assert claim1.outcome.context.endswith(
        "5 seeds per run, 10 for maze8/base; provisional: 5 of the 10 seeds declared for its "
        "final verdict"
    )
    more("one-step", 30)
    claim1 = report.assess(results)[0]
    assert claim1.outcome.context.endswith("10 seeds per run; final: the 10 declared seeds")


def test_a_first_passage_that_falls_back_shows_in_the_secondary_metric(results, cli):
    # base seed 0 is above 0 for its first 50 episodes, then at -100 to the end: it
    # "reaches" 0 at episode 10 but never stays; the others switch up at 40 and stay
    for seed in range(5):
        ret = np.where(np.arange(300) < 40, -100.0, 10.0)
        if seed == 0:
            ret = np.where(np.arange(300) < 50, 10.0, -100.0)
        write_run(results, "maze8", "base", seed, ret, np.where(ret < 0, 100, 10), "eps-per-step")
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34], reading="eps-per-step")
    res = cli("compare", "base", "one-step", "--results-dir", results.root, "--format", "json")
    assert res.exit_code == 0, res.output
    rows = {r["method"]: r for r in json.loads(res.output)}
    assert rows["base"]["stays_above_fraction"] == 0.8  # 4 of 5 seeds end above
    assert rows["base"]["stays_above_from_median"] == 50  # switch 40, window full at 50
    assert rows["one-step"]["stays_above_from_median"] == 42  # median switch 32, + 10
    text = report.build_report(results)
    assert (
        "- maze8, secondary (judges no claim): the episode from which the moving average "
        "stays at or above the threshold to the end: one-step median 42 (5 of 5 seeds end "
        "above); base median 50 (4 of 5 seeds end above)"
    ) in text


def test_the_report_says_which_device_made_each_run(results):
    # claim 4 on hand-made runs: two maze16 iterative seeds made on cuda, the rest on cpu
    maze(results, "maze8", "one-step", [30, 31, 32, 33, 34], reading="eps-per-step")
    maze(results, "maze8", "iterative", [30, 31, 32, 33, 34], reading="eps-per-step")
    maze(results, "maze16", "one-step", [90, 91, 92, 93, 94], reading="eps-per-step")
    maze(results, "maze16", "base", [90, 91, 92, 93, 94], reading="eps-per-step")
    on_gpu = {3: "cuda", 4: "cuda"}
    maze(results, "maze16", "iterative", [40] * 5, reading="eps-per-step", devices=on_gpu)
    text = report.build_report(results)
    claim4 = text[text.index("## Claim 4") :].split("\n## ")[0]
    assert "- made on: cuda: maze16/iterative seeds 3, 4; cpu: the other 23 runs" in claim4
    claim1 = text[text.index("## Claim 1") :].split("\n## ")[0]  # maze8 one-step only
    assert "- made on: all 5 runs on cpu" not in claim1  # claim 1 lacks base: runs missing
    maze(results, "maze8", "base", [60, 61, 62, 63, 64], reading="eps-per-step")
    text = report.build_report(results)
    claim1 = text[text.index("## Claim 1") :].split("\n## ")[0]
    assert "- made on: all 10 runs on cpu" in claim1
