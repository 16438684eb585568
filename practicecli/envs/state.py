"""The state of an environment in mid-episode, so a checkpoint can be taken at any step.

A checkpoint at an episode boundary needs only RNG states (the next reset is
reproducible from them). A checkpoint in mid-episode (Ctrl-C, a wall-clock
checkpoint during a 27,000-step Atari game) also needs what every layer of the
wrapper chain remembers: the maze's agent position, the frame stack, the
max-pooling buffer, the lives counter, the step counter of ``TimeLimit``. For the
emulator itself ALE's own ``cloneState(include_rng=True)`` is used, as the bytes of
``ALEState.serialize``.

``env_state`` walks the chain from the outermost wrapper inward and copies each
layer's plain attributes (never the inner env, spaces, the spec, functions or the
ALE handle); ``restore_env_state`` puts them back into a freshly made env of the
same spec.

The state is **plain values only** (``to_plain``): None, booleans, numbers, strings,
bytes, lists and string-keyed dicts, with arrays as tensors and the few other types
(tuples, deques, NumPy scalars and generators, the ALE state) as tagged dicts of
those. So a checkpoint loads with ``torch.load(weights_only=True)`` and nothing in it
is unpickled: a checkpoint may come from someone else. A value of any other type is
refused when the checkpoint is written, naming it. A state written before this (a
pickled blob) is refused, never unpickled.
"""

from __future__ import annotations

import collections
import copy
from typing import Any

import gymnasium as gym
import numpy as np
import torch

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
        "layout",  # the maze's layout: made from the spec (map file or seed)
        "_action_set",  # ALE's minimal action set: made from the game
    }
)
TAG = "__plain__"  # the key of a tagged value in the plain form


def to_plain(value: Any, where: str = "env") -> Any:
    """``value`` as plain values (see the module docstring); TypeError naming ``where``
    and the type for anything else."""
    if value is None or isinstance(value, (bool, int, float, str, bytes)):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            raise TypeError(f"{where}: an object array cannot be stored as plain values")
        return {TAG: "ndarray", "v": torch.from_numpy(np.array(value, copy=True))}
    if isinstance(value, np.generic):
        return {TAG: "npscalar", "dtype": value.dtype.str, "v": value.item()}
    if isinstance(value, np.random.Generator):
        bits = value.bit_generator
        return {TAG: "generator", "bits": type(bits).__name__, "state": bits.state}
    if isinstance(value, collections.deque):
        items = [to_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
        return {TAG: "deque", "v": items, "maxlen": value.maxlen}
    if isinstance(value, tuple):
        return {TAG: "tuple", "v": [to_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]}
    if isinstance(value, list):
        return [to_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value) and TAG not in value:
        return {k: to_plain(v, f"{where}.{k}") for k, v in value.items()}
    import ale_py

    if isinstance(value, ale_py.ALEState):
        return {TAG: "ale", "v": bytes(value.serialize())}
    raise TypeError(f"{where}: a {type(value).__name__} cannot be stored as plain values")


def from_plain(value: Any) -> Any:
    """The inverse of ``to_plain``."""
    if isinstance(value, list):
        return [from_plain(v) for v in value]
    if isinstance(value, torch.Tensor):
        return value.numpy().copy()
    if not isinstance(value, dict):
        return value
    kind = value.get(TAG)
    if kind is None:
        return {k: from_plain(v) for k, v in value.items()}
    if kind == "ndarray":
        return np.asarray(value["v"].numpy()).copy()
    if kind == "npscalar":
        return np.dtype(value["dtype"]).type(value["v"])
    if kind == "generator":
        bits = getattr(np.random, value["bits"])()
        bits.state = value["state"]
        return np.random.Generator(bits)
    if kind == "deque":
        return collections.deque((from_plain(v) for v in value["v"]), maxlen=value["maxlen"])
    if kind == "tuple":
        return tuple(from_plain(v) for v in value["v"])
    if kind == "ale":
        import ale_py

        return ale_py.ALEState(value["v"])
    raise ValueError(f"unknown plain-value tag {kind!r}")


def _layers(env: gym.Env[Any, Any]) -> list[Any]:
    out = [env]
    while isinstance(out[-1], gym.Wrapper):
        out.append(out[-1].env)
    return out


def _is_state(key: str, value: Any) -> bool:
    return key not in _STRUCTURE and not callable(value) and not isinstance(value, gym.Space)


def env_state(env: gym.Env[Any, Any]) -> list[Any]:
    """Everything the env chain remembers between two steps, as plain values: a list of
    [layer class name, attributes] from the outermost wrapper in."""
    layers = []
    for layer in _layers(env):
        name = type(layer).__name__
        attrs = {k: copy.deepcopy(v) for k, v in vars(layer).items() if _is_state(k, v)}
        if hasattr(layer, "clone_state") and hasattr(layer, "ale"):  # ale_py's AtariEnv
            attrs["__ale_state__"] = layer.clone_state(include_rng=True)
        layers.append([name, to_plain(attrs, name)])
    return layers


def restore_env_state(env: gym.Env[Any, Any], state: list[Any] | bytes) -> None:
    """Put a state from ``env_state`` back into an env made from the same spec. A pickled
    state (``bytes``, written before states were plain values) is refused: a checkpoint
    may come from someone else, and nothing in one is unpickled."""
    if isinstance(state, bytes):
        raise ValueError("its environment state is pickled (an older version's)")
    saved = [(name, from_plain(attrs)) for name, attrs in state]
    layers = _layers(env)
    names = [type(layer).__name__ for layer in layers]
    if names != [name for name, _ in saved]:
        raise ValueError(f"environment chain {names} differs from the checkpoint's")
    for layer, (_, attrs) in zip(layers, saved, strict=True):
        ale = attrs.pop("__ale_state__", None)
        vars(layer).update(attrs)
        if ale is not None:
            layer.restore_state(ale)
