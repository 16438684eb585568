"""Replay memory of uint8 observations, each stored once.

Slot i holds the observation at which action i was taken, with its reward and
terminal flag; its next observation is slot i+1. When an episode ends, its final
observation is written to a slot of its own that starts no transition. So a
transition costs one observation, plus one per episode. The same class is the RL
replay, the practice memory and the ``shared`` method's common memory.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np


class Batch(NamedTuple):
    """A minibatch of transitions, as NumPy arrays (uint8 observations)."""

    obs: np.ndarray  # (batch, *obs_shape) uint8
    actions: np.ndarray  # (batch,) int64
    rewards: np.ndarray  # (batch,) float32
    next_obs: np.ndarray  # (batch, *obs_shape) uint8
    terminated: np.ndarray  # (batch,) bool


class ReplayMemory:
    """A circular memory holding at most ``capacity`` transitions."""

    def __init__(self, capacity: int, obs_shape: tuple[int, ...], headroom: float = 0.25) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.obs_shape = tuple(obs_shape)
        self.slots = capacity + max(2, int(capacity * headroom))
        self.obs = np.zeros((self.slots, *self.obs_shape), dtype=np.uint8)
        self.actions = np.zeros(self.slots, dtype=np.int64)
        self.rewards = np.zeros(self.slots, dtype=np.float32)
        self.terminated = np.zeros(self.slots, dtype=bool)
        self.starts = np.zeros(self.slots, dtype=bool)  # slot starts a transition
        self.front = 0  # oldest live slot
        self.cursor = 0  # next slot to write
        self.live = 0  # live slots
        self.transitions = 0  # complete transitions held
        self._pending = False  # the newest slot waits for its next observation

    def __len__(self) -> int:
        return self.transitions

    def _write(
        self, obs: np.ndarray, action: int, reward: float, terminated: bool, start: bool
    ) -> None:
        if self.live == self.slots:
            self._evict()
        i = self.cursor
        self.obs[i] = obs
        self.actions[i] = action
        self.rewards[i] = reward
        self.terminated[i] = terminated
        self.starts[i] = start
        self.cursor = (i + 1) % self.slots
        self.live += 1

    def _evict(self) -> None:
        if self.starts[self.front] and not (self.live == 1 and self._pending):
            self.transitions -= 1
        self.starts[self.front] = False
        self.front = (self.front + 1) % self.slots
        self.live -= 1

    def add(
        self,
        obs: np.ndarray,
        action: int,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        truncated: bool,
    ) -> None:
        """Store (s, a, r, s', terminated). Within an episode, ``obs`` must be the
        previous call's ``next_obs`` (it is not stored twice)."""
        if self._pending:
            self.transitions += 1  # the previous transition is now complete
        self._write(obs, action, reward, terminated, start=True)
        self._pending = True
        if terminated or truncated:
            self._write(next_obs, 0, 0.0, False, start=False)
            self.transitions += 1
            self._pending = False
        while self.transitions > self.capacity:
            self._evict()

    def _valid_offsets(self) -> np.ndarray:
        offsets = np.arange(self.live)
        idx = (self.front + offsets) % self.slots
        ok = self.starts[idx]
        if self._pending:
            ok[-1] = False
        return offsets[ok]

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """Uniform sample with replacement of complete transitions."""
        if self.transitions < 1:
            raise ValueError("cannot sample from an empty replay memory")
        valid = self._valid_offsets()
        pick = valid[rng.integers(0, len(valid), size=batch_size)]
        idx = (self.front + pick) % self.slots
        nxt = (idx + 1) % self.slots
        return Batch(
            obs=self.obs[idx],
            actions=self.actions[idx],
            rewards=self.rewards[idx],
            next_obs=self.obs[nxt],
            terminated=self.terminated[idx],
        )

    def state_dict(self) -> dict[str, Any]:
        return {
            "capacity": self.capacity,
            "obs_shape": self.obs_shape,
            "slots": self.slots,
            "obs": self.obs,
            "actions": self.actions,
            "rewards": self.rewards,
            "terminated": self.terminated,
            "starts": self.starts,
            "front": self.front,
            "cursor": self.cursor,
            "live": self.live,
            "transitions": self.transitions,
            "pending": self._pending,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["slots"] != self.slots or tuple(state["obs_shape"]) != self.obs_shape:
            raise ValueError("replay checkpoint does not match this memory's shape")
        self.obs[...] = state["obs"]
        self.actions[...] = state["actions"]
        self.rewards[...] = state["rewards"]
        self.terminated[...] = state["terminated"]
        self.starts[...] = state["starts"]
        self.front = int(state["front"])
        self.cursor = int(state["cursor"])
        self.live = int(state["live"])
        self.transitions = int(state["transitions"])
        self._pending = bool(state["pending"])
