from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import practicecli  # noqa: F401  (registers the environments)
from practicecli.envs.maze import (
    AGENT_RGB,
    GOAL_RGB,
    VisualMazeEnv,
    default_layout,
    load_layout,
    parse_layout,
    random_layout,
)
from practicecli.errors import UsageError

TINY = "S.#\n..#\n..G\n"


@pytest.mark.parametrize(
    "env_id", ["practicecli/VisualMaze-8x8-v0", "practicecli/VisualMaze-16x16-v0"]
)
def test_registered_envs_pass_check_env(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    side = 80 if "8x8" in env_id else 160
    assert obs.shape == (side, side, 3) and obs.dtype == np.uint8


def test_default_layouts_shortest_paths_and_best_returns():
    l8, l16 = default_layout(8), default_layout(16)
    assert (l8.shortest_path(), l8.best_return()) == (14, 17.0)
    assert (l16.shortest_path(), l16.best_return()) == (22, 9.0)


def _tiny_env(tmp_path):
    path = tmp_path / "tiny.txt"
    path.write_text(TINY)
    return VisualMazeEnv(map_file=str(path))


def test_rewards_bumps_and_goal(tmp_path):
    env = _tiny_env(tmp_path)
    env.reset(seed=0)
    # left from the top-left corner: the boundary, -5, the agent stays
    _, r, term, trunc, info = env.step(0)
    assert (r, term, trunc, info["agent"]) == (-5.0, False, False, (0, 0))
    # up: boundary again
    assert env.step(2)[1] == -5.0
    # right: free cell, -1
    _, r, _, _, info = env.step(1)
    assert (r, info["agent"]) == (-1.0, (0, 1))
    # right again: obstacle '#', -5, stays
    _, r, _, _, info = env.step(1)
    assert (r, info["agent"]) == (-5.0, (0, 1))
    # down, down to (2, 1), right to the goal (2, 2): +30 and terminated
    assert env.step(3)[1] == -1.0
    assert env.step(3)[1] == -1.0
    obs, r, term, _, info = env.step(1)
    assert (r, term, info["agent"]) == (30.0, True, (2, 2))
    # the agent is drawn over the goal
    assert tuple(obs[25, 25]) == AGENT_RGB


def test_colours_of_the_observation(tmp_path):
    env = _tiny_env(tmp_path)
    obs, _ = env.reset(seed=0)
    assert tuple(obs[5, 5]) == AGENT_RGB  # start (0, 0)
    assert tuple(obs[5, 25]) == (0, 0, 0)  # obstacle (0, 2)
    assert tuple(obs[25, 25]) == GOAL_RGB  # goal (2, 2)
    assert tuple(obs[15, 15]) == (255, 255, 255)  # free (1, 1)


def test_truncation_after_500_steps():
    env = gym.make("practicecli/VisualMaze-8x8-v0")
    env.reset(seed=0)
    for t in range(500):
        _, _, term, trunc, _ = env.step(0)  # bump forever
        assert not term
        assert trunc == (t == 499)


@pytest.mark.parametrize(
    ("text", "fault"),
    [
        ("S..\n...\n...\n", "no goal"),
        ("S..\n..\n..G\n", "ragged rows"),
        ("S.#\n.##\n#.G\n", "unreachable"),
        ("S..\n.x.\n..G\n", "unknown character 'x'"),
        ("S..G\n....\n", "square"),
    ],
)
def test_malformed_maps_name_file_and_fault(tmp_path, text, fault):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(UsageError) as exc:
        load_layout(path)
    assert str(path) in str(exc.value)
    assert fault in str(exc.value)


def test_random_layout_is_seeded_and_solvable():
    a, b = random_layout(8, seed=3), random_layout(8, seed=3)
    assert a == b
    assert random_layout(8, seed=4) != a
    for seed in range(10):
        lay = random_layout(16, seed)
        assert 18 <= lay.shortest_path() <= 26
    env = gym.make("practicecli/VisualMaze-8x8-v0", layout_seed=3)
    assert env.unwrapped.layout == a


def test_layout_roundtrips_through_text():
    lay = default_layout(8)
    assert parse_layout(lay.to_text(), "x").walls == lay.walls
