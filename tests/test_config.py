from __future__ import annotations

import pytest

from practicecli.specs.config import config_hash, from_dict, to_dict
from practicecli.specs.overrides import apply_overrides
from practicecli.specs.profiles import resolve


def test_hash_is_content_and_ignores_the_profile_label():
    a = resolve("maze8", "base", "paper")
    assert config_hash(a) == config_hash(resolve("maze8", "base", "paper"))
    assert config_hash(a) != config_hash(apply_overrides(a, {"dqn.lr": "0.002"}))
    assert config_hash(a) != config_hash(resolve("maze8", "one-step", "paper"))
    import dataclasses

    assert config_hash(dataclasses.replace(a, profile="other")) == config_hash(a)


def test_spec_roundtrips_through_its_manifest_dict():
    s = resolve("maze16", "shared", "quick")
    assert from_dict(to_dict(s)) == s


def test_figures_share_runs():
    from practicecli.thesis.experiments import get_figure

    a = {s.config_hash for s in get_figure("fig5.5").specs("quick")}
    b = {s.config_hash for s in get_figure("fig5.10").specs("quick")}
    assert len(a) == 2 and a < b and len(b) == 6


def test_the_decision_rule_picks_the_feasible_reading_where_base_learns_most():
    from practicecli.specs.readings import choose_default

    feasible = {"literal": False, "eps-per-step": True, "careful": True}
    # More base seeds learn under careful: it wins although it is further from the text.
    assert choose_default(feasible, {"literal": 8, "eps-per-step": 3, "careful": 5}) == "careful"
    assert choose_default(feasible, {"eps-per-step": 6, "careful": 5}) == "eps-per-step"
    # A tie goes to the reading with fewer overrides (eps-per-step: 2, careful: 6).
    assert choose_default(feasible, {"eps-per-step": 4, "careful": 4}) == "eps-per-step"
    # An infeasible reading never wins, however well base learns under it.
    assert choose_default({"literal": False}, {"literal": 8}) == "literal"  # none feasible
    assert choose_default({"literal": False, "careful": True}, {"literal": 8, "careful": 0}) == (
        "careful"
    )
    with pytest.raises(ValueError, match="careful"):
        choose_default(feasible, {"eps-per-step": 1})
