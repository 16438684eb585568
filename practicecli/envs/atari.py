"""Atari 2600 games from ale-py with the DeepMind preprocessing (Section 5.2).

The chain follows OpenAI Baselines' ``wrap_deepmind`` on gymnasium's own wrappers:

``{Game}NoFrameskip-v4``  the ROM, every frame, no sticky actions, minimal action set
``AtariPreprocessing``    30 no-op starts, frame skip 4 with the max over the last two
                          frames, 84x84 grayscale (cv2 INTER_AREA), uint8
``FireReset``             press FIRE (then action 2) after a reset, where the game has FIRE
``LifeLossTerminal``      a lost life is terminal for the learner; the game goes on.
                          ``info["raw_reward"]`` keeps the game's score, ``info["game_over"]``
                          says whether the game really ended
``TransformReward(sign)`` clipped rewards for the learner
``FrameStackObservation`` the newest 4 frames, (4, 84, 84), the reset frame repeated
``TimeLimit``             27,000 agent steps (108,000 frames), as ALE's v5 default

Our reading (README): after a lost life Baselines calls ``reset`` on the wrappers,
which restarts the frame stack and takes a no-op and a FIRE step the learner never
sees. Here the game's frame stream goes on unbroken: the learner's next observation
is the stack it just saw, and it presses FIRE itself. This keeps a lost life from
costing an extra stored frame (the replay stays within 7.1 KB per transition).
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

GAMES = {"pong": "Pong", "breakout": "Breakout", "freeway": "Freeway"}
FRAME_STACK = 4
SCREEN = 84
MAX_AGENT_STEPS = 27_000  # 108,000 frames at frame skip 4


def _register() -> None:
    import ale_py

    ale_py.ALEInterface.setLoggerMode(ale_py.LoggerMode.Error)  # no banner on stderr
    gym.register_envs(ale_py)


def env_id(game: str) -> str:
    if game not in GAMES:
        raise ValueError(f"unknown Atari game {game!r} (valid: {', '.join(GAMES)})")
    return f"{GAMES[game]}NoFrameskip-v4"


class FireReset(gym.Wrapper[Any, Any, Any, Any]):
    """Press FIRE, then action 2, after each reset (Baselines' FireResetEnv)."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        meanings = env.unwrapped.get_action_meanings()  # type: ignore[attr-defined]
        if len(meanings) < 3 or meanings[1] != "FIRE":
            raise ValueError(f"{env.spec.id if env.spec else env}: no FIRE action to press")

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self.env.reset(**kwargs)
        for action in (1, 2):
            obs, _, terminated, truncated, info = self.env.step(action)
            if terminated or truncated:
                obs, info = self.env.reset()
        return obs, info


class LifeLossTerminal(gym.Wrapper[Any, Any, Any, Any]):
    """A lost life is terminal for the learner; ``info`` tells the real game's state."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self._lives = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._lives = self.env.unwrapped.ale.lives()  # type: ignore[attr-defined]
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        lives = self.env.unwrapped.ale.lives()  # type: ignore[attr-defined]
        life_lost = 0 < lives < self._lives
        self._lives = lives
        info = dict(info, raw_reward=float(reward), game_over=bool(terminated), life_lost=life_lost)
        return obs, reward, bool(terminated or life_lost), truncated, info


def sign_reward(reward: SupportsFloat) -> float:
    """The learner's reward: the sign of the game's (raw scores stay in ``info``)."""
    return float(np.sign(float(reward)))


def make_atari(
    game: str, max_episode_steps: int = MAX_AGENT_STEPS, render_mode: str | None = None
) -> gym.Env[Any, Any]:
    """The preprocessed game: observations (4, 84, 84) uint8, clipped rewards."""
    _register()
    env = gym.make(env_id(game), render_mode=render_mode)
    env = gym.wrappers.AtariPreprocessing(
        env,
        noop_max=30,
        frame_skip=4,
        screen_size=SCREEN,
        terminal_on_life_loss=False,
        grayscale_obs=True,
        scale_obs=False,
    )
    if "FIRE" in env.unwrapped.get_action_meanings():  # type: ignore[attr-defined]
        env = FireReset(env)
    env = LifeLossTerminal(env)
    env = gym.wrappers.TransformReward(env, sign_reward)
    env = gym.wrappers.FrameStackObservation(env, FRAME_STACK)
    env = gym.wrappers.TimeLimit(env, max_episode_steps=max_episode_steps)
    return env


def raw_frame(game: str, seed: int = 0, steps: int = 60) -> np.ndarray:
    """One RGB frame (210, 160, 3) of the game as the emulator draws it (Fig. 5.2-5.4)."""
    _register()
    env = gym.make(env_id(game))
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):  # a few moves in, so the game is under way
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))  # type: ignore[attr-defined]
        if terminated or truncated:
            obs, _ = env.reset()
    env.close()
    return np.asarray(obs)
