"""The checkpoint: one typed ``RunState``, and the file protocol that writes and reads it.

A run directory holds at most two checkpoints, ``store.CHECKPOINT`` and the previous
one ``store.CHECKPOINT_PREV``, each beside its sha256. Writing one: the current file
becomes the previous one, the new state is streamed to a temporary file (memories as
tensor views, never copied in memory, so an Atari checkpoint of a 7 GB replay needs no
second 7 GB), fsynced, its checksum written, and only then renamed into place. A kill
at any moment leaves at least one complete, verifiable checkpoint. Reading one checks
the checksum and the run's content hash before anything is used.

``Checkpointer`` decides when a run checkpoints (by wall time, when forced, on a
signal) and resumes it from the newest verified file. ``RunState`` is what a checkpoint
holds, written and read here only: the run's counters, rows and position, and the
learner's own state dict. Its layout on disk (``to_payload``: tensors and plain values,
one flat dict) is the one every banked checkpoint has, and every fallback for a
checkpoint written before a field existed is in ``RunState.from_payload``.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import torch

from practicecli.agent.plain import as_tensors
from practicecli.errors import Interrupted, RunFailure
from practicecli.results import files, store
from practicecli.results.rows import Counters
from practicecli.run import faults, interrupts
from practicecli.run.records import RecordsState


def tensor_bytes(obj: Any) -> int:
    """The bytes of the tensors in a (nested) state: what a checkpoint will hold."""
    if isinstance(obj, torch.Tensor):
        return obj.numel() * obj.element_size()
    if isinstance(obj, dict):
        return sum(tensor_bytes(v) for v in obj.values())
    if isinstance(obj, list | tuple):
        return sum(tensor_bytes(v) for v in obj)
    return 0


class OldCheckpoint(RunFailure):
    """A checkpoint that cannot be read without unpickling (an older version's). It is
    refused, never unpickled: the checksum proves a file whole, not who wrote it."""


@dataclass
class Episode:
    """The episode a checkpoint fell in: its last observation, return and length."""

    obs: Any  # np.ndarray
    return_: float
    length: int


# The payload's keys that are the run's own; every other top-level key is the learner's.
_RUN_KEYS = ("run_id", "config_hash", "counters", "arithmetic", "env_state", "episode")
_RECORD_KEYS = ("rows", "step_rows", "loss_acc", "sessions")


@dataclass
class RunState:
    """Everything needed to continue a run, as one object (what a checkpoint holds)."""

    run_id: str
    config_hash: str
    counters: Counters
    arithmetic: dict[str, Any] | None  # threads and compile, as the run started
    records: RecordsState
    learner: dict[str, Any]  # Learner.state_dict: networks, optimizers, memories, draws
    env_rng: dict[str, Any]  # the environment's bit generator
    env_seeded: bool  # whether the environment was reset with its seed yet
    env_state: list[Any] | bytes | None  # envs.state.env_state, mid-episode
    episode: Episode | None  # None: the checkpoint fell between episodes

    def to_payload(self) -> dict[str, Any]:
        """The layout on disk: the learner's keys at the top, the environment's draws in
        its ``rng``, beside the run's own keys."""
        learner = dict(self.learner)
        rng = dict(learner.pop("rng")) | {"env": self.env_rng, "env_seeded": self.env_seeded}
        ep = self.episode
        return learner | {
            "rng": rng,
            "rows": self.records.rows,
            "step_rows": self.records.step_rows,
            "loss_acc": self.records.loss_acc,
            "sessions": self.records.sessions,
            "run_id": self.run_id,
            "config_hash": self.config_hash,
            "counters": self.counters.to_json(),
            "arithmetic": self.arithmetic,
            "env_state": self.env_state,
            "episode": None
            if ep is None
            else {"obs": ep.obs, "return": ep.return_, "length": ep.length},
        }

    @classmethod
    def from_payload(cls, d: dict[str, Any]) -> RunState:
        """A checkpoint's payload as a ``RunState``; a key an older version did not write
        reads as what that version meant (raises KeyError where a required one is
        missing)."""
        rng = dict(d["rng"])
        env_rng, env_seeded = rng.pop("env"), bool(rng.pop("env_seeded"))
        learner = {k: v for k, v in d.items() if k not in _RUN_KEYS + _RECORD_KEYS}
        learner["rng"] = rng
        # before the networks a freeze covers were recorded, a freeze covered both
        learner["frozen_networks"] = tuple(learner.get("frozen_networks") or ("q", "practice"))
        ep = d.get("episode")
        return cls(
            run_id=str(d["run_id"]),
            config_hash=str(d["config_hash"]),
            counters=Counters.from_json(d["counters"]),
            arithmetic=d.get("arithmetic"),
            records=RecordsState(
                rows=list(d["rows"]),
                step_rows=list(d["step_rows"]),
                loss_acc=dict(d["loss_acc"]),
                sessions=list(d.get("sessions", [])),
            ),
            learner=learner,
            env_rng=env_rng,
            env_seeded=env_seeded,
            env_state=d.get("env_state"),
            episode=None
            if ep is None
            else Episode(ep["obs"], float(ep["return"]), int(ep["length"])),
        )


def _digest(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def write(run_dir: store.RunDir, state: dict[str, Any], attempt: int) -> dict[str, float]:
    """Write ``state`` (a ``RunState``'s payload, as tensors) as the run's checkpoint,
    keeping the previous one; returns its size in bytes and the seconds it took.
    ``attempt`` numbers the checkpoints of this process (fault injection can cut one
    short)."""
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


def load(path: Path, config_hash: str) -> tuple[RunState | None, str | None]:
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
        raise OldCheckpoint(
            f"{path}: written by an older version (it needs unpickling, which is never "
            "done: a checkpoint is data); remove it and the rerun starts over"
        ) from exc
    except Exception as exc:  # unreadable despite the checksum
        return None, f"it cannot be read ({type(exc).__name__})"
    if state.get("config_hash") != config_hash:
        return None, "it belongs to another configuration"
    try:
        return RunState.from_payload(state), None
    except (KeyError, TypeError) as exc:
        return None, f"it lacks part of a run's state ({type(exc).__name__}: {exc})"


def remove(run_dir: store.RunDir) -> None:
    """A finished run keeps no checkpoint."""
    for path in run_dir.checkpoints():
        for p in (path, _digest(path)):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()


class Resumable(Protocol):
    """What a ``Checkpointer`` needs of a run (the engine is one)."""

    files: store.RunDir

    def state(self) -> RunState: ...
    def load_state(self, state: RunState) -> None: ...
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
                run.load_state(state)
                self.last_position = run.position()
                self.last = self._stats_of(path)
                self.note(f"resuming {run.files.name} from {path.name} at {run.where()}")
                return True
        return False

    def _stats_of(self, path: Path) -> dict[str, float]:
        """The size and write time of the checkpoint resumed from, so that the manifests
        of the new session (``practice status``) show it before it writes one: the
        previous manifest's figures where they are that file's, else its size alone."""
        size = float(path.stat().st_size)
        try:
            m = self.run.files.manifest()
        except RunFailure:  # a corrupt manifest: the file's size is all there is
            m = None
        before = m.checkpoint_stats if m is not None else {}
        return dict(before) if before.get("bytes") == size else {"bytes": size}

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
        state = as_tensors(run.state().to_payload())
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
