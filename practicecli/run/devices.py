"""Device and thread handling: which torch device a run uses, and how many CPU threads
its arithmetic gets (rows depend on the thread count, so a run keeps the count it
started with)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch

from practicecli.errors import UsageError


def resolve_device(device: str) -> torch.device:
    """auto -> cuda if a GPU is visible, else cpu; cuda without a GPU is a usage error."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cpu":
        return torch.device("cpu")
    if device == "cuda":
        if not torch.cuda.is_available():
            raise UsageError("--device cuda: no CUDA GPU is visible (valid here: auto, cpu)")
        return torch.device("cuda")
    raise UsageError(f"unknown device {device!r} (valid: auto, cpu, cuda)")


def bf16_missing() -> list[str]:
    """The bf16 instructions this CPU lacks, in the documentation's words: [] where it
    has AVX-512 BF16 or AMX (bf16 GEMMs run natively), else both (they are emulated)."""
    from practicecli.results.provenance import cpu_info

    _, flags = cpu_info()
    return [] if {"avx512_bf16", "amx_bf16"} & flags else ["AMX", "AVX-512 BF16"]


@contextlib.contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    if n is None:
        yield
        return
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)
