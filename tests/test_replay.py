"""Replay memory, checked with index-valued observations (Dopamine's habit)."""

from __future__ import annotations

import numpy as np
import pytest

from practicecli.replay import ReplayMemory


def frame(i):
    return np.full((2, 2, 1), i, dtype=np.uint8)


def fill(mem, episodes):
    """episodes: list of (length, terminated). Observation values count up per step."""
    v = 0
    for length, terminated in episodes:
        for t in range(length):
            last = t == length - 1
            mem.add(
                frame(v),
                v % 4,
                float(v),
                frame(v + 1),
                terminated and last,
                (not terminated) and last,
            )
            v += 1
        v += 1  # the final observation's value is skipped by the next episode's reset
    return v


def test_every_sampled_transition_is_consistent():
    mem = ReplayMemory(50, (2, 2, 1))
    fill(mem, [(5, True), (7, False), (3, True)])
    assert len(mem) == 15
    b = mem.sample(500, np.random.default_rng(0))
    obs = b.obs[:, 0, 0, 0].astype(int)
    nxt = b.next_obs[:, 0, 0, 0].astype(int)
    assert np.all(nxt == obs + 1)  # the next observation, also across the episode end
    assert np.all(b.rewards == obs)
    assert np.all(b.actions == obs % 4)
    # terminal flags: only the last step of the terminated episodes (values 4 and 16)
    assert set(obs[b.terminated]) == {4, 16}
    assert not b.terminated[obs == 12].any()  # truncated, not terminal
    assert set(obs) == set(range(5)) | set(range(6, 13)) | set(range(14, 17))


def test_capacity_evicts_the_oldest_transitions():
    mem = ReplayMemory(10, (2, 2, 1))
    fill(mem, [(30, True)])
    assert len(mem) == 10
    b = mem.sample(300, np.random.default_rng(1))
    assert set(b.obs[:, 0, 0, 0].astype(int)) == set(range(20, 30))


def test_pending_transition_is_not_sampled():
    mem = ReplayMemory(10, (2, 2, 1))
    mem.add(frame(0), 0, 0.0, frame(1), False, False)
    assert len(mem) == 0
    with pytest.raises(ValueError):
        mem.sample(1, np.random.default_rng(0))
    mem.add(frame(1), 1, 1.0, frame(2), False, False)
    assert len(mem) == 1
    b = mem.sample(20, np.random.default_rng(0))
    assert np.all(b.obs == 0) and np.all(b.next_obs == 1)


def test_wrap_around_keeps_transitions_whole():
    mem = ReplayMemory(6, (2, 2, 1))
    fill(mem, [(4, True)] * 7)
    b = mem.sample(400, np.random.default_rng(2))
    assert np.all(b.next_obs[:, 0, 0, 0] == b.obs[:, 0, 0, 0] + 1)
    assert len(mem) == 6


def test_state_dict_roundtrip():
    mem = ReplayMemory(20, (2, 2, 1))
    fill(mem, [(9, True), (4, False)])
    other = ReplayMemory(20, (2, 2, 1))
    other.load_state_dict(mem.state_dict())
    a = mem.sample(50, np.random.default_rng(5))
    b = other.sample(50, np.random.default_rng(5))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
