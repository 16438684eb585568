"""The environments: the Visual Maze of Section 5.1 (``maze``), the DeepMind Atari
preprocessing on gymnasium's wrappers (``atari``), an environment's state in
mid-episode as plain values (``state``) and the one registry every other module asks
(``registry``).

May import: ``practicecli.errors``, ``practicecli.specs``."""

from practicecli.envs.maze import MazeLayout, VisualMazeEnv, load_layout, random_layout

__all__ = ["MazeLayout", "VisualMazeEnv", "load_layout", "random_layout"]
