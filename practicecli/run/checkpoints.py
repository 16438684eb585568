"""The checkpoint file protocol: state dicts in, state dicts out.

A run directory holds at most two checkpoints, ``store.CHECKPOINT`` and the previous
one ``store.CHECKPOINT_PREV``, each beside its sha256. Writing one: the current file
becomes the previous one, the new state is streamed to a temporary file (memories as
tensor views, never copied in memory, so an Atari checkpoint of a 7 GB replay needs no
second 7 GB), fsynced, its checksum written, and only then renamed into place. A kill
at any moment leaves at least one complete, verifiable checkpoint. Reading one checks
the checksum and the run's content hash before anything is used.

``Checkpointer`` decides when a run checkpoints (by wall time, when forced, on a
signal) and resumes it from the newest verified file. This module knows files, state
dicts and a run's few hooks (``Resumable``); what goes into the state is the engine's.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import time
from pathlib import Path
from typing import Any, Protocol

import torch

from practicecli.agent.plain import as_tensors
from practicecli.errors import Interrupted, RunFailure
from practicecli.results import files, store
from practicecli.run import faults, interrupts

TRUST_ENV = "PRACTICE_TRUST_CHECKPOINT"  # set by `practice run --trust-checkpoint`


def tensor_bytes(obj: Any) -> int:
    """The bytes of the tensors in a (nested) state: what a checkpoint will hold."""
    if isinstance(obj, torch.Tensor):
        return obj.numel() * obj.element_size()
    if isinstance(obj, dict):
        return sum(tensor_bytes(v) for v in obj.values())
    if isinstance(obj, list | tuple):
        return sum(tensor_bytes(v) for v in obj)
    return 0


def trusted() -> bool:
    """Whether the user vouched for the checkpoints of this run (``--trust-checkpoint``,
    passed to worker processes in the environment): only then is an older checkpoint
    that needs unpickling read."""
    return os.environ.get(TRUST_ENV) == "1"


class OldCheckpoint(RunFailure):
    """A checkpoint that cannot be read without unpickling (an older version's)."""


def _digest(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def write(run_dir: store.RunDir, state: dict[str, Any], attempt: int) -> dict[str, float]:
    """Write ``state`` as the run's checkpoint, keeping the previous one; returns its
    size in bytes and the seconds it took. ``attempt`` numbers the checkpoints of this
    process (fault injection can cut one short)."""
    t0 = time.monotonic()
    path, prev = run_dir.checkpoints()
    digest = _digest(path)
    if path.exists():  # keep the previous checkpoint until the new one is complete
        os.replace(path, prev)
        if digest.exists():
            os.replace(digest, _digest(prev))
    with files.atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            torch.save(state, faults.checkpoint_file(fh, attempt))
        files.write_text(digest, files.file_checksum(tmp) + "\n")
    return {"bytes": path.stat().st_size, "seconds": round(time.monotonic() - t0, 3)}


def load(path: Path, config_hash: str) -> tuple[dict[str, Any] | None, str | None]:
    """(state, None) for a verified checkpoint of this configuration; (None, why not)
    otherwise; (None, None) if there is no such file."""
    if not path.exists():
        return None, None
    digest = _digest(path)
    if not digest.exists():
        return None, "it has no checksum file"
    if digest.read_text().strip() != files.file_checksum(path):
        return None, "its checksum does not match (corrupt or truncated)"
    try:  # memory-mapped: the memories are copied into place, not loaded twice
        # weights_only: tensors and plain values only, nothing unpickled (a checkpoint
        # may come from someone else; the checksum proves it whole, not who wrote it)
        state: dict[str, Any] = torch.load(path, weights_only=True, mmap=True)
    except pickle.UnpicklingError as exc:
        if not trusted():
            raise OldCheckpoint(
                f"{path}: written by an older version (it needs unpickling, which is never "
                "done for a file that may come from someone else); remove it and the rerun "
                "starts over, or pass --trust-checkpoint if you wrote it"
            ) from exc
        state = torch.load(path, weights_only=False, mmap=True)
    except Exception as exc:  # unreadable despite the checksum
        return None, f"it cannot be read ({type(exc).__name__})"
    if state.get("config_hash") != config_hash:
        return None, "it belongs to another configuration"
    return state, None


def remove(run_dir: store.RunDir) -> None:
    """A finished run keeps no checkpoint."""
    for path in run_dir.checkpoints():
        for p in (path, _digest(path)):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()


class Resumable(Protocol):
    """What a ``Checkpointer`` needs of a run (the engine is one)."""

    files: store.RunDir

    def state_dict(self) -> dict[str, Any]: ...
    def load_state_dict(self, state: dict[str, Any]) -> None: ...
    def position(self) -> tuple[int, ...]: ...
    def where(self) -> str: ...
    def check_finite(self) -> None: ...
    def saved(self, status: str, error: str | None = None) -> None: ...


class Checkpointer:
    """When one run checkpoints, and its resume from the newest verified checkpoint."""

    def __init__(
        self, run: Resumable, config_hash: str, interval_s: float, note: Any = print
    ) -> None:
        self.run, self.config_hash, self.interval_s, self.note = run, config_hash, interval_s, note
        self.last_time = time.monotonic()
        self.last_position: tuple[int, ...] | None = None
        self.written = 0  # checkpoints written in this process (for fault injection)
        self.last: dict[str, float] = {}  # size and seconds of the latest one

    def resume(self) -> bool:
        """Load the newest usable checkpoint into the run; False if there is none."""
        run = self.run
        for path in run.files.checkpoints():
            state, why = load(path, self.config_hash)
            if why is not None:
                self.note(f"warning: {path} not used: {why}")
            if state is not None:
                run.load_state_dict(state)
                self.last_position = run.position()
                self.note(f"resuming {run.files.name} from {path.name} at {run.where()}")
                return True
        return False

    def checkpoint(self, announce: bool = False) -> None:
        """Write the checkpoint (atomic, checksummed, the previous one kept), then the
        rows and the manifest (``saved``). Never for a diverged run (``check_finite``),
        and not twice at one position (a signal right after a phase end). ``announce``:
        say so at once, with its size (an Atari run's replay takes 20-30 s to write)."""
        run = self.run
        if run.position() == self.last_position:
            return
        run.check_finite()
        self.written += 1
        state = as_tensors(run.state_dict())
        if announce:
            self.note(f"{run.files.name}: checkpointing ({tensor_bytes(state) / 1e6:,.0f} MB)…")
        self.last = write(run.files, state, self.written)
        run.saved("running")
        self.last_time = time.monotonic()
        self.last_position = run.position()

    def safe_point(self, force: bool = False) -> None:
        """Between two steps: stop on a signal, or checkpoint when the interval is up."""
        signum = interrupts.pending()
        if signum is not None:
            before = self.written
            self.checkpoint(announce=True)
            where = self.run.where()
            self.run.saved("interrupted", f"{interrupts.name(signum)} at {where}")
            took = f" in {self.last['seconds']:.1f} s" if self.written > before else ""
            at = f"{self.run.files.name} checkpointed at {where}{took}"
            raise Interrupted(
                signum,
                f"interrupted by {interrupts.name(signum)}: {at}; rerun the same command to resume",
                checkpointed=at,
            )
        if force or time.monotonic() - self.last_time >= self.interval_s:
            self.checkpoint()
