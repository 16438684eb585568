"""What the executors share: the options of one command's runs, how many go at once and
with how many torch threads, and what one worker does with one run (``run_in_worker``:
the same ``runner.run_one`` wherever it runs, reporting through a queue). The local pool
(``executors``) and Ray (``ray_executor``) both import it; neither imports the other's
internals."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from practicecli.errors import positive_int
from practicecli.run import interrupts, progress
from practicecli.specs.config import RunSpec, from_dict

Dispatch = Callable[[str, str, Any], None]  # (run label, event kind, payload)
Done = Callable[[RunSpec, int, Any, float], None]  # (spec, seed, RunResult, seconds)
ReporterOf = Callable[[str], Any]  # run label -> its progress.Reporter in the driver

EXECUTORS = ("local", "ray")


@dataclass(frozen=True)
class Options:
    executor: str = "local"
    workers: int = 1  # local: worker processes (1: this process)
    threads: int | None = None  # torch threads per run (None: cores / workers)
    address: str | None = None  # ray: the cluster to join (None: start one on loopback)
    cpus_per_run: float = 1.0  # ray
    gpus_per_run: float = 0.0  # ray (fractions share a GPU)
    wait: bool = False  # wait for runs another process holds
    max_retries: int = 3  # ray: a task whose worker died is retried (and resumes)
    tensorboard: str | None = None  # write TensorBoard scalars live under this directory


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (macOS)
        return os.cpu_count() or 1


def auto_workers(device: str, specs: Sequence[RunSpec] = ()) -> int:
    """How many runs go at once under ``--workers auto`` (the default).

    One worker per GPU. On a CPU, maze runs go one per core with one torch thread each,
    which made more env steps per second in all than one run with every thread (the
    measurement is on the performance page, its ratio in ``data/rates.json`` as
    ``worker_efficiency``). No more maze workers than the available memory holds
    (``maze_run_bytes`` each). A plan with an Atari run keeps one worker per 4 cores
    (a paper run holds a 7 GB replay). Never more workers than ``specs``, the runs still
    to do: a lone run gets every core.
    """
    import torch

    from practicecli.envs.registry import info

    if device != "cpu" and torch.cuda.is_available():
        n = torch.cuda.device_count()
    elif specs and all(info(s.env.id).is_grid for s in specs):
        n = cores()
        free = available_memory()
        if free is not None:
            n = min(n, max(1, free // max(maze_run_bytes(s) for s in specs)))
    else:
        n = max(1, cores() // 4)
    return max(1, min(n, len(specs))) if specs else n


def maze_run_bytes(spec: RunSpec) -> int:
    """A maze run's memory, roughly: both memories' uint8 observation pairs, the literal
    practice head as 5 float32 copies (weights, gradient, the kept gradient buffer, two
    Adam moments) and 1.5 GiB for torch and the conv nets. maze8 one-step: 2.7 GB (a
    paper one-step worker was seen at 2.6 GB resident); maze16: 6.3 GB."""
    from practicecli.envs.registry import info

    i = info(spec.env.id)
    obs = i.pixels[0] * i.pixels[1] * i.channels
    transitions = spec.dqn.replay_capacity + spec.practice.memory_size
    head = 512 * 4 * obs  # Linear(512, |A| * prod(state)), |A| = 4
    return 2 * obs * transitions + 5 * 4 * head + (3 << 29)


def available_memory() -> int | None:
    """MemAvailable from /proc/meminfo (Linux), else None (no memory cap)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def parse_workers(text: str, device: str, specs: Sequence[RunSpec] = ()) -> int:
    if text == "auto":
        return auto_workers(device, specs)
    return positive_int("--workers", text, "a positive whole number or auto")


def threads_per_run(options: Options) -> int:
    if options.threads is not None:
        return options.threads
    if options.executor == "ray":
        return max(1, int(options.cpus_per_run))
    return max(1, cores() // options.workers)


def board_of(options: Options) -> str | None:
    """The TensorBoard directory as an absolute path (workers may run elsewhere), or None."""
    return str(Path(options.tensorboard).resolve()) if options.tensorboard else None


def label_of(spec: RunSpec, seed: int) -> str:
    return f"{spec.env.id}/{spec.arm} seed {seed}"


def run_in_worker(
    spec_dict: dict[str, Any], seed: int, root: str, device: str, threads: int, wait: bool,
    queue: Any, tensorboard: str | None = None,
) -> Any:  # fmt: skip
    import torch

    from practicecli.results.store import Store
    from practicecli.run.devices import resolve_device
    from practicecli.run.runner import run_one

    torch.set_num_threads(threads)
    spec = from_dict(spec_dict)
    reporter = progress.QueueReporter(queue, label_of(spec, seed))
    try:
        with interrupts.deferred():
            board = Path(tensorboard) if tensorboard else None
            return run_one(spec, seed, Store(root), resolve_device(device), reporter, wait, board)
    finally:
        reporter._flush()
