"""The device and thread count a run computes with."""

from __future__ import annotations

import pytest
import torch

from practicecli.errors import UsageError
from practicecli.run import devices


def test_a_device_is_resolved_or_named_with_the_valid_choices():
    assert devices.resolve_device("cpu") == torch.device("cpu")
    want = "cuda" if torch.cuda.is_available() else "cpu"
    assert devices.resolve_device("auto").type == want
    with pytest.raises(UsageError, match=r"unknown device 'tpu' \(valid: auto, cpu, cuda\)"):
        devices.resolve_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(UsageError, match="no CUDA GPU is visible"):
            devices.resolve_device("cuda")


def test_threads_are_set_for_the_block_and_put_back():
    before = torch.get_num_threads()
    with devices.torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before
    with devices.torch_threads(None):
        assert torch.get_num_threads() == before


def test_bf16_is_emulated_unless_the_cpu_has_its_instructions(monkeypatch):
    from practicecli.results import provenance

    monkeypatch.setattr(provenance, "cpu_info", lambda: ("X", frozenset({"avx2"})))
    assert devices.bf16_missing() == ["AMX", "AVX-512 BF16"]
    monkeypatch.setattr(provenance, "cpu_info", lambda: ("X", frozenset({"avx512_bf16"})))
    assert devices.bf16_missing() == []
