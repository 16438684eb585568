"""`practice bench memory`: peak resident memory of one smoke run against a whole plan.

Whatever executes several runs one after another must free what a finished run held
(networks, optimizers, memories, compiled graphs); otherwise a plan of paper runs in
one process cannot survive (one Atari paper replay is 7 GB). Each measurement is a
fresh `practice run` process in one worker (``--workers 1``), its peak read from the
kernel's accounting of that child (``os.wait4``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# The largest smoke runs: maze16 with the literal practice head (157 M weights).
LARGEST = [("fig5.10", "maze16", m) for m in ("one-step", "iterative")] + [
    ("fig5.13", "breakout", "shared")
]


def _peak_of(args: list[str]) -> tuple[int, float]:
    """(peak RSS in bytes, seconds) of one `practice run ARGS` child process."""
    cmd = [sys.executable, "-m", "practicecli", "run", *args, "--workers", "1", "--device", "cpu"]
    env = {k: v for k, v in os.environ.items() if k != "PRACTICECLI_FAULT"}
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    assert proc.stderr is not None
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        from practicecli.errors import RunFailure

        tail = err.decode(errors="replace").strip().splitlines()[-1:] or [""]
        raise RunFailure(f"practice run {' '.join(args)} failed: {tail[0]}")
    return int(usage.ru_maxrss) * 1024, time.monotonic() - t0


def bench_memory(seeds: int = 2) -> dict[str, Any]:
    """Peak RSS of the largest single smoke run, and of `run all --seeds N --profile
    smoke` in one process; the second should stay within 1.5x of the first."""
    from practicecli.bench.speed import machine

    singles = {}
    with tempfile.TemporaryDirectory() as tmp:
        for fig, env, method in LARGEST:
            args = [fig, "--env", env, "--method", method, "--profile", "smoke"]
            peak, _ = _peak_of([*args, "--results-dir", str(Path(tmp) / f"{env}-{method}")])
            singles[f"{env}/{method}"] = peak
        plan, seconds = _peak_of(
            [
                "all",
                "--seeds",
                str(seeds),
                "--profile",
                "smoke",
                "--results-dir",
                str(Path(tmp) / "all"),
            ]
        )
    largest = max(singles, key=lambda k: singles[k])
    return {
        "bench": "memory",
        "single_run_peak_bytes": singles,
        "largest_single_run": largest,
        "largest_single_run_peak_gb": round(singles[largest] / 1e9, 2),
        f"run_all_seeds{seeds}_smoke_peak_gb": round(plan / 1e9, 2),
        "ratio_all_to_largest": round(plan / singles[largest], 2),
        "run_all_seconds": round(seconds, 1),
        "machine": machine(),
    }
