"""Replay memory of uint8 frames, each stored once.

Slot i holds the frame at which action i was taken, with its action, reward and
flags; its next observation ends at slot i+1. A *stream* is what the environment
produces between two resets: when a stream ends (game over or truncation) its final
frame is written to a slot of its own that starts no transition, so a transition
costs one frame, plus one per stream.

With ``stack=k`` (Atari, k = 4) an observation is the newest k frames of its stream,
rebuilt when sampled: a stack never reaches back past its stream's first frame, which
is repeated instead, exactly as gymnasium's ``FrameStackObservation`` pads after a
reset. A life loss ends the learner's episode (``terminated``) but not the stream, so
it costs no extra frame. Each slot keeps its offset in the stream (capped at k-1) to
rebuild stacks without a Python loop; the flags share one byte.

Resident memory per transition at k = 4 on 84x84 frames: 7,056 (frame) + 1 (action)
+ 4 (reward) + 1 (flags) = 7,062 bytes, plus one frame per stream. The same class is
the RL replay, the practice memory and the ``shared`` method's common memory.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

_TERMINATED = 1
_START = 2  # the slot starts a transition
_POS_SHIFT = 2  # bits 2..7: offset of the slot in its stream, capped at stack - 1
# Spare slots for final frames: one per game (lives do not count). A random Breakout
# game lasts about 150 steps (0.7%); Pong and Freeway games last thousands.
ATARI_HEADROOM = 0.015


class Batch(NamedTuple):
    """A minibatch of transitions, as NumPy arrays (uint8 observations)."""

    obs: np.ndarray  # (batch, *obs_shape) uint8
    actions: np.ndarray  # (batch,) int64
    rewards: np.ndarray  # (batch,) float32
    next_obs: np.ndarray  # (batch, *obs_shape) uint8
    terminated: np.ndarray  # (batch,) bool


class ReplayMemory:
    """A circular memory holding at most ``capacity`` transitions.

    ``frame_shape`` is the shape of one stored frame; observations are that shape
    when ``stack == 1`` (the maze's RGB images) and ``(stack, *frame_shape)`` otherwise
    (Atari's frame stacks, newest frame last). ``headroom`` is the fraction of extra
    slots for the final frames of streams; when they run out, the oldest transitions
    are evicted early. Unused slots are never touched, so they cost no resident memory.
    """

    def __init__(
        self,
        capacity: int,
        frame_shape: tuple[int, ...],
        stack: int = 1,
        headroom: float = 0.25,
    ) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be >= 1, got {capacity}")
        if not 1 <= stack <= 63:
            raise ValueError(f"frame stack must be in 1..63, got {stack}")
        self.capacity = capacity
        self.frame_shape = tuple(frame_shape)
        self.stack = stack
        self.obs_shape = self.frame_shape if stack == 1 else (stack, *self.frame_shape)
        self.slots = capacity + max(2, int(capacity * headroom))
        self.frames = np.zeros((self.slots, *self.frame_shape), dtype=np.uint8)
        self.actions = np.zeros(self.slots, dtype=np.uint8)
        self.rewards = np.zeros(self.slots, dtype=np.float32)
        self.flags = np.zeros(self.slots, dtype=np.uint8)
        self.front = 0  # oldest live slot
        self.cursor = 0  # next slot to write
        self.live = 0  # live slots
        self.transitions = 0  # complete transitions held
        self._pending = False  # the newest slot waits for its next observation
        self._pos = 0  # offset in the stream of the next frame written

    @classmethod
    def for_observations(
        cls, capacity: int, obs_shape: tuple[int, ...], frame_stack: bool
    ) -> ReplayMemory:
        """The memory for an environment's observations: (k, H, W) frame stacks store
        each frame once (Atari); anything else is stored whole, one per slot (maze)."""
        if frame_stack:
            k, *frame = obs_shape
            return cls(capacity, tuple(frame), stack=k, headroom=ATARI_HEADROOM)
        return cls(capacity, obs_shape)

    def __len__(self) -> int:
        return self.transitions

    @property
    def nbytes(self) -> int:
        """Bytes allocated (resident only once written)."""
        return self.frames.nbytes + self.actions.nbytes + self.rewards.nbytes + self.flags.nbytes

    def bytes_per_slot(self) -> int:
        return self.nbytes // self.slots

    def _write(self, frame: np.ndarray, action: int, reward: float, flags: int) -> None:
        if self.live == self.slots:
            self._evict()
        i = self.cursor
        self.frames[i] = frame
        self.actions[i] = action
        self.rewards[i] = reward
        self.flags[i] = flags | (min(self._pos, self.stack - 1) << _POS_SHIFT)
        self._pos += 1
        self.cursor = (i + 1) % self.slots
        self.live += 1

    def _evict(self) -> None:
        if self.flags[self.front] & _START and not (self.live == 1 and self._pending):
            self.transitions -= 1
        self.flags[self.front] &= np.uint8(~_START & 0xFF)
        self.front = (self.front + 1) % self.slots
        self.live -= 1

    def _newest(self, obs: np.ndarray) -> np.ndarray:
        return obs if self.stack == 1 else obs[-1]

    def add(
        self,
        obs: np.ndarray,
        action: int,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        truncated: bool,
        stream_end: bool | None = None,
    ) -> None:
        """Store (s, a, r, s', terminated).

        Within a stream, ``obs`` must be the previous call's ``next_obs`` (only its
        newest frame is stored, once). ``stream_end`` says the environment is reset
        after this step; it defaults to ``terminated or truncated``. A life loss is
        ``terminated=True, stream_end=False``: the learner's episode ends, the game
        and its frames go on.
        """
        if not 0 <= action <= 255:
            raise ValueError(f"action {action} does not fit the replay's uint8 actions")
        if stream_end is None:
            stream_end = terminated or truncated
        if self._pending:
            self.transitions += 1  # the previous transition is now complete
        flags = _START | (_TERMINATED if terminated else 0)
        self._write(self._newest(obs), action, reward, flags)
        self._pending = True
        if stream_end:
            self._write(self._newest(next_obs), 0, 0.0, 0)
            self.transitions += 1
            self._pending = False
            self._pos = 0
        while self.transitions > self.capacity:
            self._evict()

    # -- sampling --------------------------------------------------------------------
    def _valid(self, offsets: np.ndarray) -> np.ndarray:
        idx = (self.front + offsets) % self.slots
        f = self.flags[idx]
        ok = (f & _START).astype(bool)
        ok &= (f >> _POS_SHIFT).astype(np.int64) <= offsets  # its stack is still held
        if self._pending:
            ok &= offsets != self.live - 1
        return ok

    def sample_indices(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Slots of ``batch_size`` complete transitions, uniform with replacement.

        Rejection sampling over the live slots: O(batch) per call whatever the
        capacity (the few slots that start no transition are drawn again).
        """
        if self.transitions < 1:
            raise ValueError("cannot sample from an empty replay memory")
        out = np.empty(batch_size, dtype=np.int64)
        filled = 0
        for _ in range(10_000):
            if filled == batch_size:
                break
            offsets = rng.integers(0, self.live, size=batch_size - filled)
            good = offsets[self._valid(offsets)]
            out[filled : filled + len(good)] = good
            filled += len(good)
        else:  # every live slot lost its stack: a memory smaller than its frame stack
            raise ValueError(
                f"no complete transition to sample (capacity {self.capacity}, stack {self.stack})"
            )
        return (self.front + out) % self.slots

    def _stacks(self, idx: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Observations ending at slots ``idx``, ``pos`` = offsets in the stream."""
        if self.stack == 1:
            return self.frames[idx]
        back = np.arange(self.stack - 1, -1, -1)  # k-1 .. 0: oldest frame first
        lag = np.minimum(back[None, :], pos[:, None])
        return self.frames[(idx[:, None] - lag) % self.slots]

    def get(self, idx: np.ndarray) -> Batch:
        """The transitions starting at slots ``idx``."""
        pos = (self.flags[idx] >> _POS_SHIFT).astype(np.int64)
        nxt = (idx + 1) % self.slots
        return Batch(
            obs=self._stacks(idx, pos),
            actions=self.actions[idx].astype(np.int64),
            rewards=self.rewards[idx],
            next_obs=self._stacks(nxt, np.minimum(pos + 1, self.stack - 1)),
            terminated=(self.flags[idx] & _TERMINATED).astype(bool),
        )

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """Uniform sample with replacement of complete transitions."""
        return self.get(self.sample_indices(batch_size, rng))

    # -- checkpoints -----------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """The live slots (as views, oldest first: no copy of a 7 GB buffer) and counters."""
        end = self.front + self.live
        first = slice(self.front, min(end, self.slots))
        second = slice(0, max(0, end - self.slots))
        return {
            "capacity": self.capacity,
            "frame_shape": self.frame_shape,
            "stack": self.stack,
            "slots": self.slots,
            "segments": [
                {
                    "frames": self.frames[part],
                    "actions": self.actions[part],
                    "rewards": self.rewards[part],
                    "flags": self.flags[part],
                }
                for part in (first, second)
            ],
            "transitions": self.transitions,
            "pending": self._pending,
            "pos": self._pos,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if (
            state["slots"] != self.slots
            or tuple(state["frame_shape"]) != self.frame_shape
            or state["stack"] != self.stack
        ):
            raise ValueError("replay checkpoint does not match this memory's shape")
        n = 0
        for seg in state["segments"]:
            k = len(seg["flags"])
            for name in ("frames", "actions", "rewards", "flags"):
                getattr(self, name)[n : n + k] = np.asarray(seg[name])
            n += k
        self.flags[n:] = 0
        self.front = 0
        self.live = n
        self.cursor = n % self.slots
        self.transitions = int(state["transitions"])
        self._pending = bool(state["pending"])
        self._pos = int(state["pos"])
