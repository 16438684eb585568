"""Tiny end-to-end runs of every method through the real engine, gymnasium and parquet."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from practicecli.results.store import Store
from practicecli.run import checkpoints, faults
from practicecli.run.engine import Engine, NullReporter
from practicecli.run.runner import run_one
from practicecli.specs.methods import Collect, Practice, Train, Transfer
from practicecli.specs.profiles import resolve

CPU = torch.device("cpu")
METHODS = ["base", "one-step", "iterative", "shared"]


def smoke(method, **overrides):
    return resolve("maze8", method, "smoke", {k: str(v) for k, v in overrides.items()})


def rows_of(store, method):
    spec = smoke(method)
    return store.run_dir(spec, 0).episodes()


class Stop(Exception):
    """Raised from a reporter: the run stops there as a crash would (no checkpoint)."""


class StopWhen(NullReporter):
    """Stops the run at the first finished episode whose row ``when`` accepts."""

    def __init__(self, when):
        self.when = when

    def episode_done(self, row):
        if self.when(row):
            raise Stop


def test_rows_follow_the_results_contract(smoke_store):
    df = pd.read_parquet(smoke_store.runs)
    for col in (
        "env",
        "method",
        "config_hash",
        "seed",
        "episode",
        "env_step",
        "env_interactions",
        "return",
        "length",
        "epsilon",
    ):
        assert col in df.columns
    assert sorted(df["method"].unique()) == sorted(METHODS)
    assert (df.groupby(["method", "seed"]).size() == 6).all()  # smoke: 6 episodes each


def test_env_interactions_accounting(smoke_store):
    base, shared = rows_of(smoke_store, "base"), rows_of(smoke_store, "shared")
    assert (base["env_interactions"] == base["env_step"]).all()
    assert (shared["env_interactions"] == shared["env_step"]).all()  # Section 5.5
    for method in ("one-step", "iterative"):
        df = rows_of(smoke_store, method)
        # the practice collection (n_pr = 200 at smoke) counts, the RL steps count
        assert (df["env_interactions"] == df["env_step"] + 200).all()
    # env_step is cumulative RL steps: the sum of episode lengths
    assert (base["env_step"] == base["length"].cumsum()).all()


def test_epsilon_logged_per_episode_follows_the_reading(smoke_store, tmp_path):
    # the default reading, eps-per-step: an episode's ε is the one its last step used,
    # 0.99 ** (the RL steps before that step), never below 0.01
    df = rows_of(smoke_store, "base")
    want = [max(0.01, 0.99 ** (s - 1)) for s in df["env_step"]]
    assert want[0] == pytest.approx(0.99 ** (df["length"].iloc[0] - 1))  # the first episode's
    assert df["epsilon"].tolist() == pytest.approx(want)
    assert df["epsilon"].iloc[-1] < 0.99**5  # per step, it falls faster than per episode
    # literal: Table 5.1 as printed, 0.99 ** episode
    s = Store(tmp_path / "literal")
    s.ensure_writable()
    spec = resolve("maze8", "base", "smoke", None, "literal")
    run_one(spec, 0, s, CPU)
    lit = s.run_dir(spec, 0).episodes()
    assert lit["epsilon"].tolist() == pytest.approx([0.99**k for k in range(6)])


def test_same_seed_same_rows_twice(tmp_path, smoke_store):
    a = Store(tmp_path / "a")
    a.ensure_writable()
    run_one(smoke("one-step"), 0, a, CPU)  # seed 0 again, in another store
    ra = a.run_dir(smoke("one-step"), 0).episodes()
    pd.testing.assert_frame_equal(ra, rows_of(smoke_store, "one-step"))
    seed1 = smoke_store.run_dir(smoke("base"), 1).episodes()
    assert not seed1["return"].equals(rows_of(smoke_store, "base")["return"])  # another seed


def test_iterative_conv_layers_stay_locked_after_transfer(smoke_store):
    d = smoke_store.run_dir(smoke("iterative"), 0)
    after = torch.load(d.snapshot_path("after_initial_practice"))
    final = torch.load(d.snapshot_path("final"))
    for name in ("conv1.weight", "conv2.weight", "conv3.bias"):
        # Q conv == practice conv after the transfer, and never moved again
        assert torch.equal(final["q"][name], after["practice"][name])
        assert torch.equal(final["practice"][name], after["practice"][name])
    assert not torch.equal(final["q"]["fc.weight"], after["q"]["fc.weight"])


CONV = tuple(f"torso.conv{i}.{t}" for i in (1, 2, 3) for t in ("weight", "bias"))


def test_one_step_transfer_puts_the_practice_conv_into_q(tmp_path):
    """Right after one-step's Transfer phase the Q network's conv layers equal the
    practice network's (and differ from what Q had before); the head is untouched.
    Deleting the Transfer phase from one-step's schedule fails this test."""
    eng = Engine(smoke("one-step"), 0, tmp_path / "run", CPU)
    try:
        schedule = eng.schedule
        t = 2  # collect, practice, then the transfer
        for i in range(t):
            eng._run_phase(i, schedule[i])
        q, practice = eng.learner.q_net, eng.learner.practice_net
        before = {k: v.clone() for k, v in q.state_dict().items()}
        eng._run_phase(t, schedule[t])
        after_q, after_p = q.state_dict(), practice.state_dict()
        for name in CONV:
            assert torch.equal(after_q[name], after_p[name]), name
            assert not torch.equal(before[name], after_p[name]), name
        for name in ("torso.fc.weight", "q_head.weight"):  # not transferred
            assert torch.equal(after_q[name], before[name]), name
        target = eng.learner.target_net.state_dict()
        assert torch.equal(target["torso.conv1.weight"], after_p["torso.conv1.weight"])  # follows
        assert isinstance(schedule[t], Transfer)
    finally:
        eng.close()


def test_one_step_fine_tunes_the_transferred_conv(smoke_store):
    d = smoke_store.run_dir(smoke("one-step"), 0)
    after = torch.load(d.snapshot_path("after_initial_practice"))
    final = torch.load(d.snapshot_path("final"))
    assert not torch.equal(final["q"]["conv1.weight"], after["practice"]["conv1.weight"])


def test_resume_from_checkpoint_matches_an_uninterrupted_run(tmp_path, monkeypatch, smoke_store):
    """Checkpoint in mid-episode, crash later, resume: identical rows; the rows written
    after the checkpoint are rolled back."""
    spec = smoke("iterative")
    expected = rows_of(smoke_store, "iterative")  # the same run, uninterrupted

    s = Store(tmp_path / "s")
    s.ensure_writable()
    monkeypatch.setattr(faults, "_FAULTS", faults._parse("CHECKPOINT@train:50"))
    with pytest.raises(Stop):
        Engine(spec, 0, s.run_dir(spec, 0), CPU, StopWhen(lambda r: r["episode"] == 3)).run()
    monkeypatch.setattr(faults, "_FAULTS", None)
    partial = s.run_dir(spec, 0).episodes()
    assert len(partial) == (expected["env_step"] <= 50).sum() >= 1  # the checkpoint's rows
    run_one(spec, 0, s, CPU)
    pd.testing.assert_frame_equal(s.run_dir(spec, 0).episodes(), expected)


def test_a_phase_resumed_keeps_the_seconds_of_every_session(tmp_path, monkeypatch):
    """The per-phase wall time is counted at each checkpoint too, not only when a phase
    ends in one process: 1,000 s that pass in a base run's training before the
    checkpoint at env step 50 are still in ``phase_wall_s["train"]`` once a second
    process has resumed and finished it (they were lost before), and the phases' seconds
    add up to the run's ``wall_s`` but for the few real seconds of writing the end."""
    spec = smoke("base")
    offset = {"s": 0.0}
    real = time.monotonic
    monkeypatch.setattr(time, "monotonic", lambda: real() + offset["s"])

    class JumpThenStop(NullReporter):
        def episode_done(self, row):
            if row["episode"] == 0:
                assert row["env_step"] < 50  # the jump falls before the checkpoint
                offset["s"] += 1000.0  # a slow first episode, on the clock
            if row["env_step"] > 50:
                raise Stop  # killed after the checkpoint: a second process resumes

    s = Store(tmp_path / "s")
    s.ensure_writable()
    monkeypatch.setattr(faults, "_FAULTS", faults._parse("CHECKPOINT@train:50"))
    with pytest.raises(Stop):
        Engine(spec, 0, s.run_dir(spec, 0), CPU, JumpThenStop()).run()
    monkeypatch.setattr(faults, "_FAULTS", None)
    run_one(spec, 0, s, CPU)
    m = s.run_dir(spec, 0).manifest()
    assert m.status == "done"
    spent = m.counters.phase_wall_s
    assert set(spent) == {"train"}  # base: one RL phase
    assert 1000.0 <= spent["train"] <= m.wall_s < spent["train"] + 60.0


def test_a_phase_end_checkpoint_is_charged_to_the_phase_that_ended(tmp_path, monkeypatch):
    """The checkpoint written after one-step's collect phase costs the collect phase:
    a write that takes 1,000 s on the clock shows in ``phase_wall_s["collect"]``, and
    not in the practice phase that comes next (it did before)."""
    spec = smoke("one-step", checkpoint_phase_ends="all")
    offset = {"s": 0.0}
    real = time.monotonic
    monkeypatch.setattr(time, "monotonic", lambda: real() + offset["s"])
    write = checkpoints.write

    def slow_write(files, state, written):
        out = write(files, state, written)
        if written == 1:
            assert state["counters"]["phase"] == 1  # written after the collect phase
            offset["s"] += 1000.0
        return out

    monkeypatch.setattr(checkpoints, "write", slow_write)
    s = Store(tmp_path / "s")
    s.ensure_writable()
    run_one(spec, 0, s, CPU)
    m = s.run_dir(spec, 0).manifest()
    spent = m.counters.phase_wall_s
    assert {"collect", "practice", "train"} <= set(spent)
    assert 1000.0 <= spent["collect"] < 1060.0
    assert spent["practice"] < 60.0
    assert sum(spent.values()) <= m.wall_s < sum(spent.values()) + 60.0


def test_bf16_practice_loss_is_close_to_fp32():
    spec = smoke("one-step")
    e32 = Engine(spec, 0, Path("/nonexistent-unused"), CPU)
    e16 = Engine(smoke("one-step", precision="bf16"), 0, Path("/nonexistent-unused"), CPU)
    e16.learner.practice_net.load_state_dict(e32.learner.practice_net.state_dict())
    e32._collect(Collect(100))
    batch = e32.learner.practice_memory.sample(50, np.random.default_rng(0))
    l32 = e32.learner.practice_loss(batch).item()
    l16 = e16.learner.practice_loss(batch).item()
    assert l16 == pytest.approx(l32, rel=5e-2)
    q32 = e32.learner.q_net(e32.learner.tensors.to_input(batch.obs))
    e16.learner.q_net.load_state_dict(e32.learner.q_net.state_dict())
    with e16.learner.tensors.autocast():
        q16 = e16.learner.q_net(e16.learner.tensors.to_input(batch.obs)).float()
    assert torch.allclose(q16, q32, atol=5e-2, rtol=5e-2)


@pytest.mark.parametrize(("mode", "expected"), [("all", 6), ("costly", 2), ("none", 0)])
def test_checkpoints_at_phase_ends(mode, expected, tmp_path):
    """all: every collection, practice and RL phase ends with a checkpoint (but the last,
    which ends the run); costly: collection and the first practice; none: no phase end."""
    small = tmp_path / "map.txt"
    small.write_text("S..#\n.#..\n.#.#\n...G\n")  # 40x40 pixels: a small practice head
    spec = smoke("iterative", checkpoint_phase_ends=mode, **{"env.map_file": small})
    engine = Engine(spec, 0, tmp_path / "run", CPU)
    engine.run()
    sched = engine.schedule
    working = [i for i, p in enumerate(sched[:-1]) if isinstance(p, (Collect, Practice, Train))]
    assert len(sched) == 13 and len(working) == 6
    assert engine.ckpt.written == expected


def test_a_resumed_run_shows_the_checkpoint_it_resumed_from(tmp_path, monkeypatch):
    """From its first manifest on, a resumed session names the checkpoint it resumed
    from (size and write time, as the previous session recorded them): `practice
    status` showed none for up to a checkpoint interval (10 min at paper) before."""
    from practicecli.cli.status import run_state

    spec = smoke("base")

    s = Store(tmp_path / "s")
    s.ensure_writable()
    d = s.run_dir(spec, 0)
    monkeypatch.setattr(faults, "_FAULTS", faults._parse("CHECKPOINT@train:50"))
    with pytest.raises(Stop):
        Engine(spec, 0, d, CPU, StopWhen(lambda r: r["env_step"] > 50)).run()
    monkeypatch.setattr(faults, "_FAULTS", None)
    first = d.manifest().checkpoint_stats
    assert first["bytes"] == d.checkpoint.stat().st_size and first["seconds"] >= 0
    with pytest.raises(Stop):  # resumed, stopped at its next episode's end: no new checkpoint
        Engine(spec, 0, d, CPU, StopWhen(lambda r: True)).run()
    assert len(d.manifest().sessions) == 2
    assert d.manifest().checkpoint_stats == first
    shown = f"{first['bytes'] / 1e6:.1f} MB, {first['seconds']:.1f} s"
    assert run_state(d)["checkpoint"] == shown
