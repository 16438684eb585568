"""practicecli: reproduce "'Practice' for Enhancing the Performance of a Deep RL Agent".

Importing the package registers the Visual Maze environments with gymnasium:
``practicecli/VisualMaze-8x8-v0`` and ``practicecli/VisualMaze-16x16-v0``.
"""

from __future__ import annotations

import os

# PyTorch puts CPU tensors of 2 MB and more on transparent huge pages when this is set
# (read once, at its first allocation, so before torch is imported; a user's own value
# wins). The hot paths allocate and free such buffers at every update (a maze16 DQN
# update's 32 MiB fc gradient, the practice network's activations): on 4 KB pages each
# one costs thousands of page faults to touch and a costly unmap to free. The same bits
# either way (tests/test_networks.py; docs/performance.md has the figures).
os.environ.setdefault("THP_MEM_ALLOC_ENABLE", "1")

import gymnasium as gym

__version__ = "0.1.0"


def _register() -> None:
    for size in (8, 16):
        env_id = f"practicecli/VisualMaze-{size}x{size}-v0"
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="practicecli.envs.maze:VisualMazeEnv",
                max_episode_steps=500,
                kwargs={"size": size},
            )


_register()
