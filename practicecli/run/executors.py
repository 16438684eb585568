"""Where the runs of one command execute: here, in N local worker processes, or as Ray tasks.

Every executor calls the same ``runner.run_one`` on the same (spec, seed) and the same
results store, so a run's rows do not depend on where it ran, only on its spec, its
seed and the number of torch threads it computes with (the CPU kernels sum in a
different order with a different thread count; ``Options.threads`` fixes it).

Workers report to the driver through a queue (a ``multiprocessing`` queue locally, a
``ray.util.queue.Queue`` actor on Ray): phase starts, progress, returns and notes,
which the driver draws with the same progress bars as an in-process run.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from practicecli.errors import Interrupted, PracticeError, RunFailure
from practicecli.run import interrupts, progress
from practicecli.run.workers import (
    Dispatch,
    Done,
    Options,
    ReporterOf,
    board_of,
    label_of,
    run_in_worker,
    threads_per_run,
)
from practicecli.specs.config import RunSpec, to_dict

_WORKER_QUEUE: Any = None


def _init_local_worker(queue: Any, stop: Any) -> None:
    """A worker leaves the terminal's process group: a Ctrl-C reaches the driver only,
    which passes each signal on once (so a run sees one signal per Ctrl-C, and a second
    Ctrl-C stops it at once, as in one process). An idle worker ignores SIGINT."""
    global _WORKER_QUEUE, _DRIVER, _STOP
    _WORKER_QUEUE, _STOP = queue, stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(os, "setpgrp"):
        os.setpgrp()
    _DRIVER = os.getppid()
    threading.Thread(target=_exit_with_driver, daemon=True).start()


_DRIVER: int | None = None
_STOP: Any = None  # set by the driver on SIGINT/SIGTERM: start no further run


def _orphaned() -> bool:
    return _DRIVER is not None and os.getppid() != _DRIVER


def _exit_with_driver() -> None:
    """A driver killed outright (SIGKILL, OOM) cannot tell its workers; each notices it
    is orphaned within a second and sends itself SIGTERM once: a run in progress
    checkpoints and stops (then ``_local_task`` exits the process), an idle worker dies."""

    while not _orphaned():
        time.sleep(1.0)
    os.kill(os.getpid(), signal.SIGTERM)


def _local_task(
    spec_dict: dict[str, Any], seed: int, root: str, device: str, threads: int, wait: bool,
    tensorboard: str | None = None,
) -> Any:  # fmt: skip
    if _STOP is not None and _STOP.is_set():
        # The pool hands a worker one job ahead, which the driver cannot cancel: a job
        # that had not started when the signal came is not started now.
        return None
    try:
        return run_in_worker(
            spec_dict, seed, root, device, threads, wait, _WORKER_QUEUE, tensorboard
        )
    finally:
        if _orphaned():  # nobody is left to take the result or give more work
            os._exit(1)


# -- the driver --------------------------------------------------------------------------


def execute(
    jobs: Sequence[tuple[RunSpec, int]],
    root: Path,
    device: str,
    options: Options,
    reporter_of: ReporterOf,
    done: Done,
) -> None:
    """Run every job, here (one local worker), in local worker processes, or on Ray;
    ``reporter_of`` gives each run's reporter, ``done`` gets each finished run."""
    if options.executor == "local" and options.workers == 1:
        _execute_inline(jobs, root, device, options, reporter_of, done)
        return

    def dispatch(label: str, kind: str, payload: Any) -> None:
        progress.deliver(reporter_of(label), kind, payload)

    if options.executor == "ray":
        from practicecli.run import ray_executor

        ray_executor.execute(jobs, root, device, options, dispatch, done)
    else:
        _execute_pool(jobs, root, device, options, dispatch, done)


def _execute_inline(
    jobs: Sequence[tuple[RunSpec, int]],
    root: Path,
    device: str,
    options: Options,
    reporter_of: ReporterOf,
    done: Done,
) -> None:
    """One run after another in this process, with ``options.threads`` torch threads
    (every core if unset); a signal stops the run in progress at a checkpoint and no
    further run starts."""
    from practicecli.results.store import Store
    from practicecli.run.devices import resolve_device, torch_threads
    from practicecli.run.runner import run_one

    dev = resolve_device(device.split(":")[0] if device.startswith("cuda") else device)
    results = Store(root)
    with torch_threads(options.threads):
        for k, (spec, seed) in enumerate(jobs):
            reporter = reporter_of(label_of(spec, seed))
            t0 = time.monotonic()
            try:
                board = Path(options.tensorboard) if options.tensorboard else None  # cwd is ours
                result = run_one(
                    spec, seed, results, dev, reporter, wait=options.wait, tensorboard=board
                )
            finally:
                reporter.close()
            done(spec, seed, result, time.monotonic() - t0)
            signum = interrupts.pending()
            if signum is not None and k < len(jobs) - 1:
                raise Interrupted(
                    signum,
                    f"interrupted by {interrupts.name(signum)} between runs; "
                    "rerun the same command to go on",
                )


def _drain(queue: Any, dispatch: Dispatch) -> None:
    import queue as q

    while True:
        try:
            label, kind, payload = queue.get_nowait()
        except q.Empty:
            return
        dispatch(label, kind, payload)


def _execute_pool(
    jobs: Sequence[tuple[RunSpec, int]],
    root: Path,
    device: str,
    options: Options,
    dispatch: Dispatch,
    done: Done,
) -> None:
    ctx = multiprocessing.get_context("spawn")
    queue, stop = ctx.Queue(), ctx.Event()
    threads = threads_per_run(options)
    board = board_of(options)
    started: dict[cf.Future[Any], tuple[RunSpec, int, float]] = {}
    with cf.ProcessPoolExecutor(
        max_workers=options.workers,
        mp_context=ctx,
        initializer=_init_local_worker,
        initargs=(queue, stop),
    ) as pool:
        for spec, seed in jobs:
            args = (to_dict(spec), seed, str(root), device, threads, options.wait, board)
            started[pool.submit(_local_task, *args)] = (spec, seed, time.monotonic())
        _collect(started, lambda: _drain(queue, dispatch), done, pool, stop)
        _drain(queue, dispatch)


def _collect(
    started: dict[Any, tuple[RunSpec, int, float]],
    poll: Callable[[], None],
    done: Done,
    pool: cf.ProcessPoolExecutor,
    stop: Any,
) -> None:
    """Wait for the futures, polling worker events; runs already going finish (or
    checkpoint) even after another failed, and the first error is raised at the end.
    On SIGINT/SIGTERM the runs not yet started are cancelled and the signal is passed to
    every worker (they are not in the terminal's process group), so each running run
    checkpoints and stops; a second signal is passed on too, and stops them at once."""
    pending = set(started)
    error: PracticeError | None = None
    interrupted: list[Interrupted] = []  # every run a signal stopped, with where it is
    forwarded = False

    def forward(signum: int) -> None:
        for proc in list(getattr(pool, "_processes", {}).values()):
            if proc.is_alive():
                with contextlib.suppress(ProcessLookupError):
                    os.kill(proc.pid, signum)

    try:
        while pending:
            finished, pending = cf.wait(pending, timeout=0.1, return_when=cf.FIRST_COMPLETED)
            poll()
            signum = interrupts.pending()
            if signum is not None and not forwarded:
                forwarded = True
                stop.set()
                for fut in pending:
                    fut.cancel()
                forward(signum)
                pending = {f for f in pending if not f.cancelled()}
            for fut in finished:
                spec, seed, t0 = started[fut]
                try:
                    result = fut.result()
                    if result is None:  # not started: the driver was signalled first
                        continue
                except Interrupted as exc:
                    interrupted.append(exc)
                    continue
                except PracticeError as exc:
                    error = error or exc
                    continue
                except cf.process.BrokenProcessPool:
                    error = error or RunFailure(
                        f"a worker process died while running {label_of(spec, seed)}; "
                        "rerun the same command to resume from its last checkpoint"
                    )
                    continue
                done(spec, seed, result, time.monotonic() - t0)
    except KeyboardInterrupt:  # a second signal: the workers stop now too
        forward(signal.SIGINT)
        raise
    if error is not None:
        raise error
    signum = interrupts.pending()
    if interrupted:
        signum = interrupted[0].signum if signum is None else signum
        raise Interrupted(signum, interrupted_message(signum, interrupted))
    if signum is not None:
        raise Interrupted(signum, f"interrupted by {interrupts.name(signum)}; rerun to go on")


def interrupted_message(signum: int, stopped: Sequence[Interrupted]) -> str:
    """One line naming every run a signal stopped and where each resumes."""
    where = [e.checkpointed or str(e) for e in stopped]
    return (
        f"interrupted by {interrupts.name(signum)}: {'; '.join(where)}; rerun the same "
        "command to resume"
    )
