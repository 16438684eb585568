"""``--set KEY=VALUE``: parsing the pairs, and applying them to a spec, each value parsed
against its field's type and the result validated (``config.validate``)."""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal, get_args, get_origin

from practicecli.errors import UsageError, did_you_mean
from practicecli.specs.config import (
    IDENTITY_KEYS,
    LAYERS,
    RunSpec,
    field_types,
    flatten,
    validate,
)


def _field_type(cls: Any, path: list[str]) -> Any:
    t = field_types(cls)[path[0]]
    if len(path) == 1:
        return t
    return _field_type(t, path[1:])


def _parse(key: str, raw: str, t: Any) -> Any:
    origin = get_origin(t)
    args = get_args(t)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if raw.lower() in ("none", "null", ""):
            return None
        return _parse(key, raw, inner[0])
    if origin is Literal:
        if raw not in args:
            choices = ", ".join(str(a) for a in args)
            raise UsageError(f"--set {key}={raw}: invalid value {raw!r} (valid: {choices})")
        return raw
    if origin is tuple:
        items = tuple(x.strip() for x in raw.split(",") if x.strip())
        bad = [x for x in items if x not in LAYERS]
        if bad:
            raise UsageError(
                f"--set {key}={raw}: unknown layer {bad[0]!r} (valid: {', '.join(LAYERS)})"
            )
        return items
    if t is bool:
        if raw.lower() in ("true", "1", "yes"):
            return True
        if raw.lower() in ("false", "0", "no"):
            return False
        raise UsageError(f"--set {key}={raw}: expected true or false")
    if t is int:
        try:
            f = float(raw.replace("_", ""))
        except ValueError:
            raise UsageError(f"--set {key}={raw}: expected an integer, got {raw!r}") from None
        if not f.is_integer():
            raise UsageError(f"--set {key}={raw}: expected an integer, got {raw!r}")
        return int(f)
    if t is float:
        try:
            return float(raw)
        except ValueError:
            raise UsageError(f"--set {key}={raw}: expected a number, got {raw!r}") from None
    if t is str:
        return raw
    raise UsageError(f"--set {key}: cannot set a field of type {t}")


def replace_path(obj: Any, path: list[str], value: Any) -> Any:
    """``obj`` with the field at ``path`` (a dotted key, split) set to ``value``."""
    if len(path) == 1:
        return dataclasses.replace(obj, **{path[0]: value})
    child = getattr(obj, path[0])
    return dataclasses.replace(obj, **{path[0]: replace_path(child, path[1:], value)})


def parse_overrides(items: list[str]) -> dict[str, str]:
    """``["dqn.lr=1e-3", ...]`` -> ``{"dqn.lr": "1e-3"}``; keys are checked by apply."""
    out: dict[str, str] = {}
    for item in items:
        if "=" not in item:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE, for example dqn.lr=0.001")
        key, raw = item.split("=", 1)
        out[key.strip()] = raw.strip()
    return out


def apply_overrides(spec: RunSpec, overrides: dict[str, str]) -> RunSpec:
    """Set fields by dotted key, parsed against the field's type, then validate."""
    valid = flatten(spec)
    for key, raw in overrides.items():
        if key == "reading":
            raise UsageError("--set reading: a label; choose a reading with --reading NAME")
        if key in IDENTITY_KEYS:
            raise UsageError(f"--set {key}: fixed by the figure; choose another target instead")
        if key not in valid:
            raise UsageError(
                f"--set {key}: unknown key{did_you_mean(key, valid)} (valid keys: `practice "
                f"show TARGET` lists them, e.g. {', '.join(list(valid)[2:6])})"
            )
        t = _field_type(RunSpec, key.split("."))
        spec = replace_path(spec, key.split("."), _parse(key, raw, t))
    validate(spec)
    return spec
