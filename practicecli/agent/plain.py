"""Plain values for checkpoints: what ``torch.load(weights_only=True)`` reads back
without unpickling anything. The agent's memories hand their state through here, and
the checkpoint protocol (``run.checkpoints``) writes it."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


def as_tensors(obj: Any) -> Any:
    """NumPy arrays -> torch tensors sharing their memory, so torch.save streams them;
    NumPy scalars -> Python numbers. What is left is what ``torch.load(weights_only=
    True)`` reads without unpickling anything: tensors, numbers, strings, bytes, None,
    and lists, tuples and dicts of them."""
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj))
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: as_tensors(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [as_tensors(v) for v in obj]
    if isinstance(obj, tuple):
        return tuple(as_tensors(v) for v in obj)
    return obj
