from __future__ import annotations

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
