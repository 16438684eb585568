"""The state of an environment in mid-episode, so a checkpoint can be taken at any step.

A checkpoint at an episode boundary needs only RNG states (the next reset is
reproducible from them). A checkpoint in mid-episode (Ctrl-C, a wall-clock
checkpoint during a 27,000-step Atari game) also needs what every layer of the
wrapper chain remembers: the maze's agent position, the frame stack, the
max-pooling buffer, the lives counter, the step counter of ``TimeLimit``. For the
emulator itself ALE's own ``cloneState(include_rng=True)`` is used.

``env_state`` walks the chain from the outermost wrapper inward and copies each
layer's plain attributes (never the inner env, spaces, the spec, functions or the
ALE handle); ``restore_env_state`` puts them back into a freshly made env of the
same spec.
"""

from __future__ import annotations

import copy
import pickle
from typing import Any

import gymnasium as gym

# Attributes that are structure, not state: rebuilt identically by make_env.
_STRUCTURE = frozenset(
    {
        "env",
        "_env",
        "observation_space",
        "action_space",
        "_observation_space",
        "_action_space",
        "spec",
        "_cached_spec",
        "metadata",
        "render_mode",
        "ale",
        "_ezpickle_args",
        "_ezpickle_kwargs",
        "_saved_kwargs",  # gymnasium's RecordConstructorArgs: constructor arguments
    }
)


def _layers(env: gym.Env[Any, Any]) -> list[Any]:
    out = [env]
    while isinstance(out[-1], gym.Wrapper):
        out.append(out[-1].env)
    return out


def _is_state(key: str, value: Any) -> bool:
    return key not in _STRUCTURE and not callable(value) and not isinstance(value, gym.Space)


def env_state(env: gym.Env[Any, Any]) -> bytes:
    """Everything the env chain remembers between two steps, as bytes."""
    layers = []
    for layer in _layers(env):
        attrs = {k: copy.deepcopy(v) for k, v in vars(layer).items() if _is_state(k, v)}
        if hasattr(layer, "clone_state") and hasattr(layer, "ale"):  # ale_py's AtariEnv
            attrs["__ale_state__"] = layer.clone_state(include_rng=True)
        layers.append((type(layer).__name__, attrs))
    return pickle.dumps(layers)


def restore_env_state(env: gym.Env[Any, Any], blob: bytes) -> None:
    """Put a state from ``env_state`` back into an env made from the same spec."""
    saved = pickle.loads(blob)
    layers = _layers(env)
    names = [type(layer).__name__ for layer in layers]
    if names != [name for name, _ in saved]:
        raise ValueError(f"environment chain {names} differs from the checkpoint's")
    for layer, (_, attrs) in zip(layers, saved, strict=True):
        ale = attrs.pop("__ale_state__", None)
        vars(layer).update(attrs)
        if ale is not None:
            layer.restore_state(ale)
