"""The verdict rules' arithmetic: a comparison judged on its interval, verdicts combined,
and caveats (too few seeds, a shrunk profile) that make a verdict inconclusive with what
the numbers lean to."""

from __future__ import annotations

from practicecli.thesis import claims, judging, report
from practicecli.thesis.claims import Verdict
from practicecli.thesis.judging import caveated

PAPER, QUICK = {"maze8": "paper"}, {"maze8": "quick"}
SUPPORTED, NOT, INCONCLUSIVE = (Verdict(c) for c in ("supported", "not supported", "inconclusive"))
OVERLAP = Verdict("inconclusive", ("intervals overlap",))


def test_a_comparison_is_described_with_its_statistic_interval_and_margin():
    less = judging.Judged(
        claims.Comparison("maze8", "time", "one-step", "less", "base"),
        18.0, 108.0, -95.0, -85.5, 0.0, "supported",
    )  # fmt: skip
    assert judging.describe(less) == (
        "- maze8 time: one-step median 18.0, base 108; difference one-step - base 95% CI "
        "[-95.0, -85.5] → less (one-step vs base): **supported**"
    )
    never = judging.Judged(
        claims.Comparison("freeway", "final", "iterative", "equal", "one-step"),
        3.0, 2.5, -report.stats.CENSORED, 1.0, 0.4, "inconclusive",
    )  # fmt: skip
    assert judging.describe(never) == (
        "- freeway final: iterative mean 3.0, one-step 2.5; difference iterative - one-step "
        "95% CI [-never, 1.0], margin ±0.4 → equal (iterative vs one-step): **inconclusive**"
    )
    both_never = judging.Judged(
        claims.Comparison("maze16", "time", "iterative", "less", "base"),
        report.stats.CENSORED, report.stats.CENSORED, 0.0, 0.0, 0.0, "inconclusive",
    )  # fmt: skip
    assert judging.describe(both_never) == (
        "- maze16 time: iterative median not reached, base not reached; difference "
        "iterative - base: none to measure, both medians are 'never' in every resample "
        "→ less (iterative vs base): **inconclusive**"
    )


def test_combine():
    assert judging.combine(["supported", "supported"]) == "supported"
    assert judging.combine(["supported", "inconclusive"]) == "inconclusive"
    assert judging.combine(["inconclusive", "not supported"]) == "not supported"
    assert judging.combine([]) == "inconclusive"


def said(verdict, seeds, profiles, caveats=()):
    """The words of a verdict caveated."""
    return str(caveated(verdict, seeds, profiles, caveats))


def test_a_paper_verdict_on_five_seeds_stands():
    assert caveated(SUPPORTED, {5}, PAPER) == SUPPORTED
    assert said(OVERLAP, {5, 6}, PAPER) == "inconclusive (intervals overlap)"


def test_few_seeds_or_a_shrunk_profile_make_it_inconclusive_and_say_which_way_it_leans():
    got = caveated(SUPPORTED, {2, 5}, PAPER)
    assert got == Verdict("inconclusive", ("only 2 seeds",), lean=SUPPORTED)
    assert str(got) == "inconclusive (only 2 seeds); the numbers lean: supported"
    assert said(NOT, {5}, QUICK) == (
        "inconclusive (shrunk profile `quick`); the numbers lean: not supported"
    )


def test_an_inconclusive_verdict_gets_its_reasons_in_one_list():
    assert said(INCONCLUSIVE, {5}, QUICK) == "inconclusive (shrunk profile `quick`)"
    assert said(INCONCLUSIVE, {5}, PAPER) == "inconclusive"
    assert said(OVERLAP, {3}, QUICK) == (
        "inconclusive (only 3 seeds, shrunk profile `quick`, intervals overlap)"
    )
    missing = Verdict("inconclusive", ("runs missing: a; make them with `b`",), runs_missing=True)
    got = caveated(missing, {3}, PAPER)
    assert got.runs_missing and got.caveats == ("only 3 seeds", *missing.caveats)


def test_panels_at_different_profiles_name_each_shrunk_one_with_its_environment():
    mixed = {"maze8": "paper", "maze16": "quick"}
    assert said(SUPPORTED, {5}, mixed) == (
        "inconclusive (shrunk profile `quick` for maze16); the numbers lean: supported"
    )
    two = {"maze8": "smoke", "maze16": "quick"}
    assert said(OVERLAP, {5}, two) == (
        "inconclusive (shrunk profile `smoke` for maze8, shrunk profile `quick` for maze16, "
        "intervals overlap)"
    )
    assert caveated(SUPPORTED, {5}, {"maze8": "paper", "maze16": "paper"}) == SUPPORTED


def test_caveats_of_the_claim_itself_come_first_and_claim7_combines_its_figures():
    got = judging.claim7_combined([("maze8", "not supported")], set(), QUICK)
    assert str(got) == (
        "inconclusive (one of the two figures only, shrunk profile `quick`); "
        "the numbers lean: maze8: not supported"
    )
    assert got.category == "inconclusive" and got.lean.category == "not supported"
    both = judging.claim7_combined([("maze8", "supported"), ("pong", "supported")], {5}, PAPER)
    assert str(both) == "maze8: supported; pong: supported" and both.category == "supported"
    split = judging.claim7_combined([("maze8", "supported"), ("pong", "not supported")], {5}, PAPER)
    assert split.category == "not supported"  # combined as a claim's comparisons are


def test_a_value_never_reached_keeps_its_sign():
    assert judging.fmt(float("inf")) == "not reached"
    assert judging.fmt(-float("inf")) == "-not reached"
    assert judging.fmt(report.stats.CENSORED) == "not reached"
    assert judging.fmt(-report.stats.CENSORED) == "-not reached"
    assert judging.fmt(1234.4) == "1,234" and judging.fmt(-12.34) == "-12.3"


def test_claim7_judged_on_one_figure_only_is_inconclusive():
    one = judging.claim7_combined([("maze8", "supported")], {5}, PAPER)
    assert str(one) == (
        "inconclusive (one of the two figures only); the numbers lean: maze8: supported"
    )
    both = [("maze8", "supported"), ("breakout", "supported")]
    assert str(judging.claim7_combined(both, {5}, PAPER)) == "maze8: supported; breakout: supported"
