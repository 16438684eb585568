"""How the report words a verdict: the numbers' verdict, made inconclusive by too few
seeds or a shrunk profile, with each reason said once."""

from __future__ import annotations

from practicecli.report import _caveated


def test_a_paper_verdict_on_five_seeds_stands():
    assert _caveated("supported", {5}, "paper") == "supported"
    assert _caveated("inconclusive (intervals overlap)", {5, 6}, "paper") == (
        "inconclusive (intervals overlap)"
    )


def test_few_seeds_or_a_shrunk_profile_make_it_inconclusive_and_say_which_way_it_leans():
    assert _caveated("supported", {2, 5}, "paper") == (
        "inconclusive (only 2 seeds); the numbers lean: supported"
    )
    assert _caveated("not supported", {5}, "quick") == (
        "inconclusive (shrunk profile `quick`); the numbers lean: not supported"
    )


def test_an_inconclusive_verdict_gets_its_reasons_in_one_list():
    assert _caveated("inconclusive (intervals overlap)", {3}, "quick") == (
        "inconclusive (only 3 seeds, shrunk profile `quick`, intervals overlap)"
    )
    # two panels' verdicts joined: not folded, each keeps its own words
    both = "supported (8x8: comparable); inconclusive (16x16: intervals overlap)"
    assert _caveated(both, {5}, "quick") == (
        f"inconclusive (shrunk profile `quick`); the numbers lean: {both}"
    )


def test_caveats_of_the_claim_itself_come_first():
    partial = ["one of the two figures only"]
    got = _caveated("maze8: not supported (3% ...)", set(), "quick", partial)
    assert got == (
        "inconclusive (one of the two figures only, shrunk profile `quick`); "
        "the numbers lean: maze8: not supported (3% ...)"
    )
    assert _caveated("maze8: supported", set(), "paper") == "maze8: supported"
