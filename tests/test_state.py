"""An environment's state in mid-episode as plain values: put back into a fresh env of
the same spec, the next steps are the same."""

from __future__ import annotations

import collections

import numpy as np
import pytest

from practicecli.envs import registry
from practicecli.envs.state import env_state, from_plain, restore_env_state, to_plain
from practicecli.specs.profiles import resolve


def test_plain_values_round_trip_and_anything_else_is_named():
    value = {"q": collections.deque([1, 2], maxlen=3), "t": (np.int16(4), "x"),
             "a": np.eye(2, dtype=np.float32), "g": np.random.default_rng(5)}  # fmt: skip
    back = from_plain(to_plain(value))
    assert back["q"] == collections.deque([1, 2], maxlen=3) and back["q"].maxlen == 3
    assert back["t"] == (4, "x") and back["t"][0].dtype == np.int16
    assert np.array_equal(back["a"], np.eye(2)) and back["a"].dtype == np.float32
    assert back["g"].integers(1000) == np.random.default_rng(5).integers(1000)
    with pytest.raises(TypeError, match=r"env\.f: a function cannot be stored as plain values"):
        to_plain({"f": lambda: 0})
    with pytest.raises(TypeError, match="an object array"):
        to_plain(np.array([object()]))


def test_a_maze_resumed_mid_episode_takes_the_same_steps():
    spec = resolve("maze8", "base", "smoke")
    env = registry.make_env(spec)
    env.reset(seed=3)
    for a in (0, 1, 1):
        env.step(a)
    saved = env_state(env)
    after = [env.step(a)[:3] for a in (2, 3, 1)]
    fresh = registry.make_env(spec)
    fresh.reset(seed=99)  # another episode entirely, then the saved state put back
    restore_env_state(fresh, saved)
    again = [fresh.step(a)[:3] for a in (2, 3, 1)]
    for (o1, r1, t1), (o2, r2, t2) in zip(after, again, strict=True):
        assert np.array_equal(o1, o2) and (r1, t1) == (r2, t2)
    with pytest.raises(ValueError, match="pickled"):
        restore_env_state(fresh, b"\x80\x04N.")  # an older version's: never unpickled
