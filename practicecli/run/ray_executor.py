"""The Ray executor: each run a Ray task on a private loopback cluster or a running one.

A task calls the same ``workers.run_in_worker`` as a local worker, reports through a
``ray.util.queue.Queue`` actor, and is retried (and resumes from its checkpoint) if its
worker dies. A private cluster listens on 127.0.0.1 only.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from practicecli.errors import Interrupted, PracticeError, RunFailure, UsageError
from practicecli.run import interrupts
from practicecli.run.workers import (
    Dispatch,
    Done,
    Options,
    board_of,
    cores,
    label_of,
    run_in_worker,
    threads_per_run,
)
from practicecli.specs.config import RunSpec, to_dict


def check_address(address: str) -> None:
    """A ``host:port`` where nothing listens, in one line: Ray itself retries such an
    address for minutes, printing only log lines."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not (sep and port.isdigit()):
        return  # `auto` and the like: Ray finds the cluster itself
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as exc:
        raise RunFailure(
            f"--address {address}: nothing answers there ({exc.strerror or exc}); "
            f"start the cluster first (`ray start --head --port={port}`) or give "
            "the address `ray start` printed"
        ) from None


def _join_ray(ray: Any, address: str) -> None:
    """``ray.init`` on a running cluster (``check_address`` has probed it), its failure
    in one line."""
    try:
        ray.init(address=address, log_to_driver=False)
    except Exception as exc:  # a refused authentication token, a Ray version mismatch
        lines = str(exc).strip().splitlines() or [type(exc).__name__]
        raise RunFailure(f"--address {address}: cannot join the Ray cluster: {lines[0]}") from None


def execute(
    jobs: Sequence[tuple[RunSpec, int]],
    root: Path,
    device: str,
    options: Options,
    dispatch: Dispatch,
    done: Done,
) -> None:
    host = (options.address or "127.0.0.1").rsplit(":", 1)[0]
    if host in ("127.0.0.1", "localhost", "::1", "[::1]"):
        # Ray on one machine, loopback only: without this Ray swaps 127.0.0.1 for the
        # machine's outward address (read when Ray is imported, so set it first).
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    try:
        import ray
        from ray.util.queue import Queue
    except ImportError:
        raise UsageError(
            "--executor ray: Ray is not installed (pip install 'practicecli[ray]')"
        ) from None
    started_here = False
    if not ray.is_initialized():
        if options.address:
            _join_ray(ray, options.address)
        else:  # a private single-machine cluster, on loopback only
            ray.init(
                num_cpus=cores(),
                include_dashboard=False,
                _node_ip_address="127.0.0.1",
                object_store_memory=100 * 1024 * 1024,
                log_to_driver=False,
            )
        started_here = True
    try:
        queue = Queue()
        task = ray.remote(run_in_worker).options(
            num_cpus=options.cpus_per_run,
            num_gpus=options.gpus_per_run,
            max_retries=options.max_retries,  # a dead worker: retried, resumes
            retry_exceptions=False,
        )
        threads = threads_per_run(options)
        # the workers write it: a shared file system on a multi-machine cluster
        board = board_of(options)
        refs: dict[Any, tuple[RunSpec, int, float]] = {}
        for spec, seed in jobs:
            args = (to_dict(spec), seed, str(root.resolve()), device, threads, options.wait)
            refs[task.remote(*args, queue, board)] = (spec, seed, time.monotonic())

        def poll() -> None:
            n = queue.qsize()
            for label, kind, payload in queue.get_nowait_batch(n) if n else []:
                dispatch(label, kind, payload)

        pending = list(refs)
        error: BaseException | None = None
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=0.2)
            poll()
            for ref in ready:
                spec, seed, t0 = refs[ref]
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayTaskError as exc:
                    cause = getattr(exc, "cause", None)
                    error = error or (
                        cause
                        if isinstance(cause, PracticeError)
                        else RunFailure(f"{label_of(spec, seed)}: {str(exc).splitlines()[0]}")
                    )
                    continue
                except ray.exceptions.RayError as exc:
                    error = error or RunFailure(
                        f"{label_of(spec, seed)}: {type(exc).__name__} after "
                        f"{options.max_retries} retries; rerun to resume from its checkpoint"
                    )
                    continue
                done(spec, seed, result, time.monotonic() - t0)
            signum = interrupts.pending()
            if signum is not None and error is None:
                for ref in pending:
                    ray.cancel(ref)
                error = Interrupted(
                    signum,
                    f"interrupted by {interrupts.name(signum)}: unfinished Ray tasks cancelled "
                    "(each resumes from its last checkpoint); rerun the same command to go on",
                )
                break
        poll()
        if error is not None:
            raise error
    finally:
        if started_here:
            ray.shutdown()
