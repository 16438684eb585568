"""One run in a store: skip it when done, hold its lock (or wait for it), run or resume
it with the engine, and record a failure in its manifest. Every executor calls
``run_one``; a ``RunResult`` is what they report back.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from practicecli.errors import Diverged, RunFailure, disk_error
from practicecli.results import store
from practicecli.run.engine import Engine
from practicecli.run.progress import NullReporter, Reporter
from practicecli.specs.config import RunSpec


@dataclass
class RunResult:
    run_dir: Path
    status: str  # "done", "skipped" (already done), "locked" (another process runs it)
    episodes: int
    env_steps: int
    env_interactions: int
    wall_s: float
    final_return: float | None
    holder: str | None = None  # status "locked": who runs it


def _skip_if_done(run_dir: store.RunDir) -> RunResult | None:
    m = run_dir.manifest()
    if m is None or not m.is_done:
        return None
    c = m.counters
    return RunResult(
        run_dir.path, "skipped", c.episode, c.env_step, c.env_interactions,
        float(m.wall_s), None,
    )  # fmt: skip


def run_one(
    spec: RunSpec,
    seed: int,
    results: store.Store,
    device: torch.device,
    reporter: Reporter | None = None,
    wait: bool = False,
    tensorboard: Path | None = None,
) -> RunResult:
    """Run (or skip, or resume) one run in the store, holding its lock.

    A run another process holds is skipped (status ``locked``) or, with ``wait``,
    waited for; a finished run is skipped.
    """
    run_dir = results.run_dir(spec, seed)
    done = _skip_if_done(run_dir)
    if done is not None:
        return done
    lock = run_dir.lock()
    if not lock.acquire():
        holder = store.describe_holder(lock.holder() or {})
        if not wait:
            return RunResult(run_dir.path, "locked", 0, 0, 0, 0.0, None, holder=holder)
        (reporter or NullReporter()).note(f"{run_dir.name} is being run by {holder}; waiting")
        lock.acquire(wait=True)
    try:
        done = _skip_if_done(run_dir)  # the other process may have finished it
        if done is not None:
            return done
        run_dir.remove_partial_files()  # writes a kill cut short
        engine = Engine(spec, seed, run_dir, device, reporter, tensorboard)
        try:
            final = engine.run()
            c = engine.counters
            return RunResult(
                run_dir.path, "done", c.episode, c.env_step, c.env_interactions, c.wall_s, final
            )
        except Diverged as exc:
            kept = Diverged.kept_or_not(any(p.exists() for p in run_dir.checkpoints()))
            message = f"{exc}; stopped ({kept})"
            engine.write_failure(message)
            raise RunFailure(message) from None
        except RunFailure as exc:
            engine.write_failure(str(exc))
            raise
        except OSError as exc:
            message = disk_error(exc, run_dir.path)
            engine.write_failure(message)
            raise RunFailure(message) from None
        finally:
            engine.close()
    finally:
        lock.release()
