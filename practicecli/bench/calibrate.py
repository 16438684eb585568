"""This machine's rates for the estimates (``practice bench calibrate``): a few hundred
steps of each phase measured here, and the slowdown of 1-thread workers side by side,
in about a minute (two with Atari). ``cli.bench`` saves them in the user's rates cache
(``run.costs``)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

from practicecli.bench.speed import _practice_steps, _timed, bench_throughput


def practice_rate(env_id: str, device: torch.device, steps: int = 3) -> float:
    """Seconds per practice update on the engine's path (the taken-action slice, fused
    Adam, the paper's batch), after one warm-up update."""
    import tempfile
    from pathlib import Path

    from practicecli.run.engine import Engine
    from practicecli.specs.methods import Collect
    from practicecli.specs.profiles import resolve

    spec = resolve(env_id, "one-step", "smoke", {"practice.batch_size": str(
        resolve(env_id, "one-step", "paper").practice.batch_size)})  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        eng = Engine(spec, 0, Path(tmp) / "run", device)
        opt = eng.learner.practice_opt
        assert opt is not None
        eng._collect(Collect(200))
        rng = np.random.default_rng(0)
        _practice_steps(eng, opt, 1, rng)
        return _timed(lambda: _practice_steps(eng, opt, steps, rng), device) / steps


def collect_rate(env_id: str = "breakout", steps: int = 400) -> float:
    """Seconds per random-action env step (what filling a practice memory costs)."""
    from practicecli.envs import registry
    from practicecli.specs.profiles import resolve

    env = registry.make_env(resolve(env_id, "base", "smoke"))
    env.reset(seed=0)
    env.action_space.seed(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    took = time.perf_counter() - t0
    env.close()
    return took / steps


CALIBRATION = {  # env -> RL env steps after learning starts (and the starts), about 10 s each
    "maze8": (400, None),
    "maze16": (120, None),
    "breakout": (1_500, 1_000),
}


def calibrate(
    device: torch.device, atari: bool = True, note: Any = None, envs: list[str] | None = None
) -> list[dict]:
    """This machine's rates, measured in about a minute (two with Atari): per env,
    seconds per RL env step of base DQN at the paper settings after learning starts
    (Atari: Breakout stands for all three games, as in the packaged rates; compiled as
    a paper run is) and per practice update; seconds per random transition. ``envs``:
    only these. Rows: kind, env, value, source."""
    from practicecli.envs import registry

    threads = torch.get_num_threads()
    rows = []

    def add(kind: str, env: str | None, value: float, source: str) -> None:
        rows.append({"kind": kind, "env": env, "value": round(value, 6),
                     "source": f"{source}, {threads} torch threads"})  # fmt: skip
        if note is not None:
            unit = "" if kind == "worker_efficiency" else " s"
            note(f"{kind} {env or ''}: {value:.4g}{unit}")

    def wanted(env: str) -> bool:
        if not registry.is_grid(env) and not atari:
            return False
        return envs is None or env in envs or (env == "breakout" and bool(
            set(envs) & set(registry.games())))  # fmt: skip

    for env, (steps, starts) in CALIBRATION.items():
        if not wanted(env):
            continue
        total = steps + (starts if starts is not None else 50)
        row = bench_throughput(env, total, device, "fp32", "auto", 10_000, starts)
        sps = row["sps_after_learning_starts"]
        if env == "maze8":
            eff = worker_efficiency(sps)
            add("worker_efficiency", None, eff, "practice bench calibrate: maze8 in 1-thread "
                "worker processes side by side, against one run on every core")  # fmt: skip
        games = [e for e in registry.games() if wanted(e) and (envs is None or e in envs)]
        games = [env] if registry.is_grid(env) else games
        for game in games:
            add("seconds_per_env_step", game, 1.0 / sps,
                f"practice bench calibrate: {env}, {total:,} RL steps of base DQN "
                f"({'compiled' if row['compiled'] else 'eager'})")  # fmt: skip
    for env in registry.ENVS:
        if not wanted(env) or (envs is not None and env not in envs):
            continue
        add("seconds_per_practice_step", env, practice_rate(env, device),
            "practice bench calibrate: 3 practice updates after a warm-up")  # fmt: skip
    add("seconds_per_collect_step", None, collect_rate(), "practice bench calibrate: 400 "
        "random Breakout steps")  # fmt: skip
    return rows


def _one_thread_maze8(steps: int) -> float:
    """In a worker process: maze8 env steps per second with one torch thread."""
    torch.set_num_threads(1)
    return float(bench_throughput("maze8", steps, torch.device("cpu"), "fp32", "off")[
        "sps_after_learning_starts"])  # fmt: skip


def worker_efficiency(alone_sps: float, steps: int = 450) -> float:
    """A maze8 run's speed as one of ``cores`` 1-thread workers side by side, relative to
    one run alone on every core (``alone_sps``): the factor the plan estimates divide
    by. Measured with real worker processes, as `practice run --workers` starts them."""
    import multiprocessing as mp
    import os
    from concurrent.futures import ProcessPoolExecutor

    n = max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)
    if n < 2:
        return 1.0
    with ProcessPoolExecutor(n, mp_context=mp.get_context("spawn")) as pool:
        rates = list(pool.map(_one_thread_maze8, [steps] * n))
    return float(np.mean(rates)) / alone_sps
