"""Plain values for checkpoints: NumPy in, what ``torch.load(weights_only=True)`` reads out."""

from __future__ import annotations

import numpy as np
import torch

from practicecli.agent.plain import as_tensors


def test_arrays_become_tensors_that_share_memory_and_scalars_become_numbers(tmp_path):
    frames = np.arange(12, dtype=np.uint8).reshape(3, 4)
    state = {"obs": frames, "n": np.int64(7), "eps": np.float32(0.5), "tags": ("a", [np.int8(2)])}
    out = as_tensors(state)
    assert isinstance(out["obs"], torch.Tensor) and out["obs"].dtype == torch.uint8
    frames[0, 0] = 99  # no copy: the checkpoint streams the array's own memory
    assert int(out["obs"][0, 0]) == 99
    assert out["n"] == 7 and type(out["n"]) is int and out["eps"] == 0.5
    assert out["tags"] == ("a", [2]) and type(out["tags"][1][0]) is int
    torch.save(out, tmp_path / "s.pt")
    back = torch.load(tmp_path / "s.pt", weights_only=True)  # nothing to unpickle
    assert back["obs"].tolist()[0] == [99, 1, 2, 3] and back["tags"] == ("a", [2])


def test_a_strided_array_is_made_contiguous_first():
    a = np.arange(16, dtype=np.float32).reshape(4, 4)[:, ::2]
    t = as_tensors(a)
    assert t.is_contiguous() and t.tolist() == [[0, 2], [4, 6], [8, 10], [12, 14]]
