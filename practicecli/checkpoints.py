"""The checkpoint file protocol: state dicts in, state dicts out.

A run directory holds at most two checkpoints, ``store.CHECKPOINT`` and the previous
one ``store.CHECKPOINT_PREV``, each beside its sha256. Writing one: the current file
becomes the previous one, the new state is streamed to a temporary file (memories as
tensor views, never copied in memory, so an Atari checkpoint of a 7 GB replay needs no
second 7 GB), fsynced, its checksum written, and only then renamed into place. A kill
at any moment leaves at least one complete, verifiable checkpoint. Reading one checks
the checksum and the run's content hash before anything is used.

This module knows files and state dicts; what goes into the state is the engine's.
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from practicecli import faults, store

NAMES = (store.CHECKPOINT, store.CHECKPOINT_PREV)  # newest first: the order to try


def as_tensors(obj: Any) -> Any:
    """NumPy arrays -> torch tensors sharing their memory, so torch.save streams them."""
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj))
    if isinstance(obj, dict):
        return {k: as_tensors(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [as_tensors(v) for v in obj]
    return obj


def _digest(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def write(run_dir: Path, state: dict[str, Any], attempt: int) -> dict[str, float]:
    """Write ``state`` as the run's checkpoint, keeping the previous one; returns its
    size in bytes and the seconds it took. ``attempt`` numbers the checkpoints of this
    process (fault injection can cut one short)."""
    t0 = time.monotonic()
    path = run_dir / store.CHECKPOINT
    digest = _digest(path)
    if path.exists():  # keep the previous checkpoint until the new one is complete
        os.replace(path, run_dir / store.CHECKPOINT_PREV)
        if digest.exists():
            os.replace(digest, _digest(run_dir / store.CHECKPOINT_PREV))
    with store.atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            torch.save(state, faults.checkpoint_file(fh, attempt))
        store.write_text(digest, store.file_checksum(tmp) + "\n")
    return {"bytes": path.stat().st_size, "seconds": round(time.monotonic() - t0, 3)}


def load(path: Path, config_hash: str) -> tuple[dict[str, Any] | None, str | None]:
    """(state, None) for a verified checkpoint of this configuration; (None, why not)
    otherwise; (None, None) if there is no such file."""
    if not path.exists():
        return None, None
    digest = _digest(path)
    if not digest.exists():
        return None, "it has no checksum file"
    if digest.read_text().strip() != store.file_checksum(path):
        return None, "its checksum does not match (corrupt or truncated)"
    try:  # memory-mapped: the memories are copied into place, not loaded twice
        state: dict[str, Any] = torch.load(path, weights_only=False, mmap=True)
    except Exception as exc:  # unreadable despite the checksum
        return None, f"it cannot be read ({type(exc).__name__})"
    if state.get("config_hash") != config_hash:
        return None, "it belongs to another configuration"
    return state, None


def remove(run_dir: Path) -> None:
    """A finished run keeps no checkpoint."""
    for name in NAMES:
        for p in (run_dir / name, _digest(run_dir / name)):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
