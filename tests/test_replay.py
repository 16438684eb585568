"""Replay memory, checked with index-valued observations (Dopamine's habit)."""

from __future__ import annotations

import numpy as np
import pytest

from practicecli.agent.replay import ATARI_HEADROOM, ReplayMemory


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


# -- frame stacks (Atari) ------------------------------------------------------------


def stream_play(mem, games, k=4):
    """Feed ``mem`` as the engine does and return {first frame value: obs seen}.

    games: list of (lives, steps per life, truncated). Frame values count up by one per
    env step, so every stack is identifiable; the stack seen by the agent is built as
    FrameStackObservation does (repeat the reset frame, keep going across life losses).
    """
    seen: dict[int, tuple[np.ndarray, np.ndarray, bool]] = {}
    v = 0
    for lives, per_life, truncated in games:
        stack = [v] * k
        for life in range(lives):
            for t in range(per_life):
                obs = np.stack([np.full((3, 3), x % 256, np.uint8) for x in stack])
                v += 1
                nstack = [*stack[1:], v]
                nxt = np.stack([np.full((3, 3), x % 256, np.uint8) for x in nstack])
                last_step = t == per_life - 1
                game_over = last_step and life == lives - 1
                term = last_step and not (game_over and truncated)
                mem.add(obs, v % 3, float(v), nxt, term, game_over and truncated, game_over)
                seen[int(obs[-1, 0, 0])] = (obs, nxt, term)
                stack = nstack
        v += 1  # the next game's reset frame is a new frame
    return seen


def test_stacks_equal_what_the_agent_saw_across_lives_games_and_wraparound():
    mem = ReplayMemory(40, (3, 3), stack=4, headroom=0.25)
    # 3 games: lives of 5 steps, then a truncated game, then wrap around several times
    seen = stream_play(mem, [(3, 5, False), (2, 4, True), (1, 3, False)] * 4)
    assert len(mem) == 40
    b = mem.sample(2000, np.random.default_rng(0))
    newest = b.obs[:, -1, 0, 0]
    for i in range(len(newest)):
        obs, nxt, term = seen[int(newest[i])]
        assert np.array_equal(b.obs[i], obs)
        assert np.array_equal(b.next_obs[i], nxt)
        assert b.terminated[i] == term
    # a life loss is terminal for the learner but the stack goes on: 4 frames, no repeat
    lost = b.terminated & (b.next_obs[:, 0, 0, 0] != b.next_obs[:, 1, 0, 0])
    assert lost.any()


def test_stack_at_a_reset_repeats_the_first_frame_only():
    mem = ReplayMemory(20, (3, 3), stack=4)
    stream_play(mem, [(1, 6, False), (1, 6, False)])
    b = mem.get(np.arange(mem.live))
    # slot 0: first frame of game 1, repeated; slot 2: frames 0,0,1,2
    assert b.obs[0, :, 0, 0].tolist() == [0, 0, 0, 0]
    assert b.obs[2, :, 0, 0].tolist() == [0, 0, 1, 2]
    assert b.next_obs[2, :, 0, 0].tolist() == [0, 1, 2, 3]
    # slot 7 is game 2's reset frame (value 7): never mixed with game 1's frames
    assert b.obs[7, :, 0, 0].tolist() == [7, 7, 7, 7]
    assert b.obs[8, :, 0, 0].tolist() == [7, 7, 7, 8]


def test_evicted_frames_are_never_sampled():
    mem = ReplayMemory(10, (3, 3), stack=4)
    seen = stream_play(mem, [(1, 37, False)])
    b = mem.sample(500, np.random.default_rng(3))
    newest = b.obs[:, -1, 0, 0].astype(int)
    assert newest.min() >= 37 - 10  # only the 10 newest transitions (some lose their stack)
    for i in range(len(newest)):
        assert np.array_equal(b.obs[i], seen[newest[i]][0])


def test_atari_transition_costs_one_frame_and_six_bytes():
    mem = ReplayMemory(1000, (84, 84), stack=4, headroom=ATARI_HEADROOM)
    assert mem.bytes_per_slot() == 84 * 84 + 1 + 4 + 1
    # even if every spare slot for games' final frames were used
    assert mem.nbytes / mem.capacity < 7200


def test_stack_state_dict_roundtrip_after_wraparound():
    mem = ReplayMemory(15, (3, 3), stack=4)
    stream_play(mem, [(2, 7, False)] * 3)
    other = ReplayMemory(15, (3, 3), stack=4)
    other.load_state_dict(mem.state_dict())
    a = mem.sample(80, np.random.default_rng(9))
    b = other.sample(80, np.random.default_rng(9))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    stream_play(mem, [(1, 4, False)])
    stream_play(other, [(1, 4, False)])
    assert np.array_equal(
        mem.sample(30, np.random.default_rng(1)).obs, other.sample(30, np.random.default_rng(1)).obs
    )


def test_memory_smaller_than_its_stack_refuses_to_sample_instead_of_hanging():
    mem = ReplayMemory(2, (3, 3), stack=4)
    stream_play(mem, [(1, 10, False)])
    assert len(mem) == 2  # held, but each one's stack reaches into evicted frames
    with pytest.raises(ValueError, match="no complete transition"):
        mem.sample(4, np.random.default_rng(0))
