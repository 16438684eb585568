"""Named variants (practicecli/specs/variants.py): what each changes, where it is defined, and
that its runs carry its name apart from the plain method's."""

from __future__ import annotations

import pytest
import torch

from practicecli.errors import UsageError
from practicecli.results.store import Store, run_id
from practicecli.run.engine import Engine
from practicecli.specs.methods import Freeze, Train, Transfer, build_schedule
from practicecli.specs.profiles import resolve


def test_one_step_locked_is_one_step_with_the_lock_and_nothing_else():
    plain = resolve("maze8", "one-step", "paper")
    locked = resolve("maze8", "one-step-locked", "paper")
    assert (locked.method, locked.variant) == ("one-step", "one-step-locked")
    assert locked.arm == "one-step-locked" and plain.arm == "one-step"
    assert plain.config_hash != locked.config_hash
    a, b = build_schedule(plain), build_schedule(locked)
    # the same phases, with the conv lock of both networks right after the transfer
    conv = ("conv1", "conv2", "conv3")
    assert isinstance(b[2], Transfer) and b[3] == Freeze(conv, ("q", "practice"))
    assert b[:3] + b[4:] == a
    assert isinstance(b[4], Train) and b[4].amount == 300
    # the plain method's hash is what it was before variants existed (banked runs)
    assert plain.config_hash == "67d761f430bb"


def test_practice4x_quadruples_the_initial_practice_only():
    plain = resolve("breakout", "one-step", "quick")
    arm = resolve("breakout", "one-step-practice4x", "quick")
    assert (plain.practice.initial_steps, arm.practice.initial_steps) == (5_000, 20_000)
    assert arm.practice.memory_size == plain.practice.memory_size == 10_000
    assert arm.schedule == plain.schedule and arm.dqn == plain.dqn
    assert run_id(arm, 2) == f"breakout-one-step-practice4x-{arm.config_hash}-s2"


def test_a_variant_is_refused_where_it_is_not_defined():
    with pytest.raises(UsageError, match="variant 'one-step-locked' is defined on maze8, maze16"):
        resolve("breakout", "one-step-locked", "quick")
    with pytest.raises(UsageError, match="one-step-practice4x"):  # named among the valid
        resolve("maze8", "no-such-method", "quick")


def test_the_lock_holds_through_rl_training(tmp_path):
    """A smoke run of one-step-locked: after RL the Q network's conv layers are still the
    practice network's, while plain one-step fine-tunes them."""
    results = Store(tmp_path)
    results.ensure_writable()
    out = {}
    for arm in ("one-step", "one-step-locked"):
        spec = resolve("maze8", arm, "smoke")
        eng = Engine(spec, 0, results.run_dir(spec, 0), torch.device("cpu"))
        eng.run()
        q, p = eng.learner.q_net.torso, eng.learner.practice_net.torso
        convs = ("conv1", "conv2", "conv3")
        out[arm] = all(torch.equal(getattr(q, n).weight, getattr(p, n).weight) for n in convs)
        rows = results.run_dir(spec, 0).episodes()
        assert set(rows["method"]) == {arm}
        eng.close()
    assert out == {"one-step": False, "one-step-locked": True}
