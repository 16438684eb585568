"""What every module needs to know about an environment, in one place.

Modules ask ``info(env_id)`` (grid or game, grid size, pixel size, channels and their
order, the thesis's threshold) instead of testing id strings, and build environments
and maze layouts here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import gymnasium as gym

from practicecli.errors import UsageError

if TYPE_CHECKING:
    from practicecli.envs.maze import MazeLayout
    from practicecli.specs.config import RunSpec


@dataclass(frozen=True)
class EnvInfo:
    """One environment id of the thesis."""

    id: str
    kind: Literal["grid", "game"]  # the Visual Maze, or an Atari game
    grid: int | None  # N of an N x N maze (None for games)
    pixels: tuple[int, int]  # (height, width) of one observation
    channels: int  # RGB (3) on the maze; the 4-frame stack on Atari
    channels_first: bool  # observations (C, H, W) (Atari) or (H, W, C) (the maze)
    threshold: float  # the thesis's dotted line (our reading on Atari)
    x_unit: Literal["episodes", "env steps"]  # the x-axis of its reward curves

    @property
    def is_grid(self) -> bool:
        return self.kind == "grid"


# The dotted threshold lines. Maze: 0 (Section 5.3.1). The thesis draws Atari thresholds
# without giving their values; our reading: Pong 0 (as many points won as lost),
# Breakout 20 and Freeway 20 (well above random play, 1.7 and 0).
ENVS: dict[str, EnvInfo] = {
    e.id: e
    for e in [
        EnvInfo("maze8", "grid", 8, (80, 80), 3, False, 0.0, "episodes"),
        EnvInfo("maze16", "grid", 16, (160, 160), 3, False, 0.0, "episodes"),
        EnvInfo("pong", "game", None, (84, 84), 4, True, 0.0, "env steps"),
        EnvInfo("breakout", "game", None, (84, 84), 4, True, 20.0, "env steps"),
        EnvInfo("freeway", "game", None, (84, 84), 4, True, 20.0, "env steps"),
    ]
}


class RegistryMismatch(RuntimeError):
    """The environment tables disagree: a programming error, named at import."""


def check_tables(
    registry: dict[str, EnvInfo] | None = None,
    env_ids: tuple[str, ...] | None = None,
    games: dict[str, str] | None = None,
    rates: dict[str, Any] | None = None,
) -> None:
    """The registry against every other table of environment facts: ``config.ENVS``
    (and its maze and Atari halves), the Atari game table ``envs.atari.GAMES`` and the
    packaged rates (``data/rates.json``: env-step and practice rates per env). Raises
    ``RegistryMismatch`` naming the first missing piece. Runs at import with the real
    tables; the arguments replace them (the tests plant a mismatch)."""
    import json
    from importlib import resources

    from practicecli.envs.atari import GAMES
    from practicecli.specs.config import ATARI_ENVS, MAZE_ENVS
    from practicecli.specs.config import ENVS as SPEC_ENVS

    reg = ENVS if registry is None else registry
    ids = SPEC_ENVS if env_ids is None else env_ids
    games = GAMES if games is None else games
    if rates is None:
        rates = json.loads(resources.files("practicecli.data").joinpath("rates.json").read_text())
    for e in ids:
        if e not in reg:
            raise RegistryMismatch(f"{e}: in config.ENVS but not in envs.registry.ENVS")
    for e, i in reg.items():
        if e not in ids:
            raise RegistryMismatch(f"{e}: in envs.registry.ENVS but not in config.ENVS")
        if env_ids is None and e not in (MAZE_ENVS if i.is_grid else ATARI_ENVS):
            raise RegistryMismatch(f"{e}: its kind {i.kind!r} disagrees with config's env lists")
        if not i.is_grid and e not in games:
            raise RegistryMismatch(f"{e}: a game with no entry in envs.atari.GAMES")
        for kind in ("seconds_per_env_step", "seconds_per_practice_step"):
            if e not in rates.get(kind, {}):
                raise RegistryMismatch(f"{e}: no {kind} in data/rates.json")
    for g in games:
        if g not in reg:
            raise RegistryMismatch(f"{g}: in envs.atari.GAMES but not in envs.registry.ENVS")


def grids() -> tuple[str, ...]:
    """The Visual Maze's ids (maze8, maze16), in order."""
    return tuple(e for e, i in ENVS.items() if i.is_grid)


def games() -> tuple[str, ...]:
    """The Atari games' ids, in order."""
    return tuple(e for e, i in ENVS.items() if not i.is_grid)


def is_grid(env_id: str) -> bool:
    """Whether ``env_id`` is a Visual Maze (unknown ids: a usage error, as ``info``)."""
    return info(env_id).is_grid


def info(env_id: str) -> EnvInfo:
    if env_id not in ENVS:
        raise UsageError(f"unknown environment {env_id!r} (valid: {', '.join(ENVS)})")
    return ENVS[env_id]


def layout_of(spec: RunSpec) -> MazeLayout:
    """The maze layout a spec uses: its map file, a seeded random one, or the default."""
    from practicecli.envs.maze import choose_layout

    e = spec.env
    grid = info(e.id).grid
    if grid is None:
        raise UsageError(
            f"{e.id} is not a maze (valid: {', '.join(i for i in ENVS if ENVS[i].grid)})"
        )
    return choose_layout(grid, e.map_file, e.layout_seed)


def make_env(spec: RunSpec) -> gym.Env[Any, Any]:
    """The environment of a spec, through gymnasium's registry."""
    e = spec.env
    i = info(e.id)
    if i.grid is not None:
        return gym.make(
            f"practicecli/VisualMaze-{i.grid}x{i.grid}-v0",
            max_episode_steps=e.max_episode_steps,
            map_file=e.map_file,
            layout_seed=e.layout_seed,
        )
    from practicecli.envs.atari import make_atari

    return make_atari(e.id, max_episode_steps=e.max_episode_steps)


def game_over(terminated: Any, truncated: Any, info: dict[str, Any]) -> bool:
    """Whether the environment must be reset: Atari's ``info`` tells a lost life
    (terminal for the learner only) from the end of the game."""
    if truncated:
        return True
    return bool(info.get("game_over", terminated))


check_tables()  # a missing entry fails at import, naming the missing piece
