"""Environments: the Visual Maze of Section 5.1 (and, later, the Atari games)."""

from practicecli.envs.maze import MazeLayout, VisualMazeEnv, load_layout, random_layout

__all__ = ["MazeLayout", "VisualMazeEnv", "load_layout", "random_layout"]
