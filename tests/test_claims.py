"""The claims as data, and a verdict as data: what each claim judges, and the words a
verdict prints (nothing reads a verdict back out of them)."""

from __future__ import annotations

from practicecli.envs import registry
from practicecli.thesis import experiments
from practicecli.thesis.claims import CATEGORIES, CLAIMS, Verdict


def test_every_claim_names_figures_that_exist_and_runs_a_rule_can_judge():
    assert [c.number for c in CLAIMS] == [1, 2, 3, 4, 5, 6, 7]
    for claim in CLAIMS:
        for fid in claim.figure.split("+"):
            experiments.get_figure(fid)  # raises for an unknown id
        if claim.judged_by == "activations":
            assert not claim.comparisons, claim.number  # claim 7 has its own rule
            continue
        assert claim.comparisons, claim.number
        for c in claim.comparisons:
            registry.info(c.env)
            assert c.a != c.b and c.rule(), (claim.number, c)


def test_a_verdict_prints_each_of_its_shapes():
    assert str(Verdict("supported")) == "supported"
    few = Verdict("inconclusive", ("only 2 seeds", "shrunk profile `quick`"))
    assert str(few) == "inconclusive (only 2 seeds, shrunk profile `quick`)"
    lean = Verdict("inconclusive", ("only 2 seeds",), lean=Verdict("not supported"))
    assert str(lean) == "inconclusive (only 2 seeds); the numbers lean: not supported"
    parts = Verdict("supported", parts=(("maze8", "supported"), ("pong", "supported")))
    assert str(parts) == "maze8: supported; pong: supported"
    both = ("under reading literal (a)", "under reading literal (b)")
    infeasible = Verdict("infeasible", lean=Verdict("supported"), infeasible=both)
    assert str(infeasible) == (
        "infeasible under reading literal (a); infeasible under reading literal (b); supported"
    )
    assert {v.category for v in (few, lean, parts, infeasible)} <= set(CATEGORIES)
    assert Verdict("supported").reason() == "" and few.reason() == (
        "only 2 seeds, shrunk profile `quick`"
    )
