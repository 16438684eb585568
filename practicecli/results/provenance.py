"""What a run was made with: the code's commit, library versions, the CPU, the time."""

from __future__ import annotations

import functools
import os
import platform
import subprocess
import time
from pathlib import Path

COMMIT_ENV = "PRACTICE_GIT_COMMIT"  # the commit, where git cannot tell it


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the code this process runs: read once, at the first manifest a
    process writes (asking again later would name whatever the checkout has moved to
    since, while the process keeps running the code it imported)."""
    here = Path(__file__).resolve().parent
    # a copy of the tree without its .git (a borrowed GPU machine's) is told its commit
    told = os.environ.get(COMMIT_ENV) or None
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return told
    return (out.stdout.strip() or told) if out.returncode == 0 else told


def versions() -> dict[str, str]:
    import gymnasium
    import numpy
    import pandas
    import pyarrow
    import torch

    from practicecli import __version__

    return {
        "practicecli": __version__,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": numpy.__version__,
        "gymnasium": gymnasium.__version__,
        "pandas": pandas.__version__,
        "pyarrow": pyarrow.__version__,
        "platform": platform.platform(),
    }


@functools.lru_cache(maxsize=1)
def cpu_info() -> tuple[str, frozenset[str]]:
    """The CPU's model name and flags (``/proc/cpuinfo``; the platform's words elsewhere)."""
    model, flags = platform.processor() or platform.machine(), frozenset[str]()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and model in ("", platform.machine()):
                    model = value.strip()
                elif key.strip() == "flags":
                    flags = frozenset(value.split())
                    break
    except OSError:
        pass
    return model, flags


# The flags that change CPU kernel speed most, in the words the documentation uses.
ISA_FLAGS = {"avx2": "AVX2", "avx512f": "AVX-512", "avx512_bf16": "AVX-512 bf16", "amx_tile": "AMX"}


def describe_cpu(model: str, flags: frozenset[str]) -> str:
    """A CPU in a few words: "AMD EPYC (AVX2)", "Intel Xeon ... (AVX2, AVX-512, AMX)"."""
    isa = [words for flag, words in ISA_FLAGS.items() if flag in flags]
    return f"{model} ({', '.join(isa)})" if isa else model


def cpu_id() -> str | None:
    """The CPU's family and model numbers, as /proc/cpuinfo gives them ("family 25 model
    1"): what tells two CPUs of one model name apart (an AMD EPYC of family 23 is a Zen 1
    or 2, of family 25 a Zen 3 or 4, at very different speeds). None where unknown."""
    found: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() in ("cpu family", "model") and key.strip() not in found:
                    found[key.strip()] = value.strip()
                if len(found) == 2 or not line.strip():
                    break
    except OSError:
        return None
    if len(found) < 2:
        return None
    return f"family {found['cpu family']} model {found['model']}"


def cpu() -> str:
    """This machine's CPU in a few words (``describe_cpu``)."""
    return describe_cpu(*cpu_info())


def session(wall_s_before: float, device: str = "cpu") -> dict[str, object]:
    """One process's stretch of a run: where it ran (the CPU, and the GPU's name on
    cuda), the code's commit, when it started, and the run's wall time before it (so a
    resumed run's time splits by machine, and a run resumed under other code says so)."""
    out: dict[str, object] = {
        "cpu": cpu(), "commit": git_commit(), "started": now(),
        "wall_s_before": round(wall_s_before, 3),
    }  # fmt: skip
    if cpu_id() is not None:
        out["cpu_id"] = cpu_id()
    if device.startswith("cuda"):
        import torch

        out["gpu"] = torch.cuda.get_device_name(torch.device(device))
    return out


def sessions_with_wall(sessions: list[dict], wall_s: float) -> list[dict]:
    """``sessions`` with each one's own ``wall_s``: up to the next one's start, the last
    one up to ``wall_s`` (the run's total so far)."""
    if not sessions:  # a run that failed before its first session began (a refused resume)
        return []
    ends = [float(s["wall_s_before"]) for s in sessions[1:]] + [wall_s]
    return [
        s | {"wall_s": round(end - float(s["wall_s_before"]), 3)}
        for s, end in zip(sessions, ends, strict=True)
    ]


def now() -> str:
    """Local time with its offset, as manifests and locks write it."""
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")
