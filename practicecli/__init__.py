"""practicecli: reproduce "'Practice' for Enhancing the Performance of a Deep RL Agent".

Importing the package registers the Visual Maze environments with gymnasium:
``practicecli/VisualMaze-8x8-v0`` and ``practicecli/VisualMaze-16x16-v0``.
"""

from __future__ import annotations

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
