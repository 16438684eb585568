"""The results store: the one module that knows what a run directory holds.

Layout under ``<results-dir>``::

    store.json                       schema version of the store
    runs/<run id>/episodes.parquet   per-episode rows (rows.EpisodeRow)
    runs/<run id>/_manifest.json     resolved spec, versions, git commit, status, timings
    runs/<run id>/_steps.parquet     step-level logs (ε, losses; rows.StepRow)
    runs/<run id>/_checkpoint.pt     everything needed to continue the run (and .prev)
    runs/<run id>/_snapshots/*.pt    torso weights at phase ends (activation figures)
    runs/<run id>/_lock              held (flock) by the process running it: pid, host

pyarrow's dataset discovery skips names starting with ``_`` or ``.``, so
``pandas.read_parquet("<results-dir>/runs")`` reads exactly the episode rows of
every run. ``RunDir`` owns every path of a run and every read and write of its files
(written atomically, ``files.py``); ``Manifest`` is the typed ``_manifest.json``;
``Store`` is a directory of runs.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import socket
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from practicecli.errors import RunFailure, UsageError
from practicecli.results import files, provenance
from practicecli.results.rows import Counters, EpisodeRow, StepRow
from practicecli.specs.config import RunSpec, from_dict, to_dict

SCHEMA_VERSION = 1

# The files of a run directory: spelled here and nowhere else.
EPISODES = "episodes.parquet"
STEPS = "_steps.parquet"
MANIFEST = "_manifest.json"
SNAPSHOTS = "_snapshots"
CHECKPOINT = "_checkpoint.pt"  # and its ".sha256" (practicecli.run.checkpoints)
CHECKPOINT_PREV = "_checkpoint.prev.pt"
LOCK = "_lock"
LAST_CHECKPOINT = "last_checkpoint"  # the manifest's key for the latest checkpoint's cost


def run_id(spec: RunSpec, seed: int) -> str:
    return f"{spec.env.id}-{spec.arm}-{spec.config_hash}-s{seed}"


REQUIRED = ("run_id", "env", "method", "config_hash", "seed", "status")  # Manifest's


def _spec_of(obj: Any, where: Path | None) -> RunSpec | None:
    """A manifest's ``spec`` as a ``RunSpec`` ({} or absent: none); a spec this version
    cannot build is a corrupt manifest, named."""
    if not obj:
        return None
    try:
        return _spec_from_json(json.dumps(obj, sort_keys=True))
    except (TypeError, ValueError, AttributeError) as exc:
        where_ = f"{where / MANIFEST}" if where is not None else "manifest"
        raise RunFailure(f"{where_}: corrupt manifest (its spec: {exc})") from exc


@functools.lru_cache(maxsize=4096)
def _spec_from_json(blob: str) -> RunSpec:
    """A spec built once per distinct text: a report reads every manifest of a store once
    per run key, and a spec is frozen, so one object serves every read of the same text."""
    return from_dict(json.loads(blob))


@dataclass
class Manifest:
    """A run's ``_manifest.json``: what the run is, how far it got, what it ran on.

    Written by the engine at every checkpoint and at the end; ``dir`` is where it was
    read from (not written). Manifests written before a field existed read with its
    default (``reading`` literal); keys this version does not know are kept in ``extra``.
    """

    run_id: str
    env: str
    method: str
    config_hash: str
    seed: int
    status: str  # running, interrupted, failed, done
    spec: RunSpec | None = None  # the resolved spec (None: a manifest written without one)
    counters: Counters = field(default_factory=Counters)
    profile: str = "?"
    reading: str = "literal"
    error: str | None = None  # failed: why; interrupted: by which signal, where
    schedule: list[str] = field(default_factory=list)  # the phases, in words
    device: str = "?"
    torch_threads: int | None = None  # of the process that wrote this manifest
    arithmetic: dict[str, Any] | None = None  # threads and compile, as the run started
    versions: dict[str, str] = field(default_factory=dict)
    git_commit: str | None = None
    wall_s: float = 0.0  # seconds of wall time over every session of the run
    # one per process that ran it: cpu, started, wall_s_before, wall_s (provenance.session)
    sessions: list[dict[str, Any]] = field(default_factory=list)
    # the latest checkpoint's bytes and seconds (JSON key ``LAST_CHECKPOINT``)
    checkpoint_stats: dict[str, float] = field(default_factory=dict)
    updated: str | None = None
    # a finished run's files besides this manifest: relative path -> sha256 (integrity.py)
    files: dict[str, str] | None = None
    # a finished run's own cost per unit (costs.measured_rates), for the estimates
    rates: dict[str, Any] | None = None
    schema_version: int = SCHEMA_VERSION
    extra: dict[str, Any] = field(default_factory=dict, repr=False)
    dir: Path | None = field(default=None, compare=False, repr=False)

    @property
    def is_done(self) -> bool:
        """Finished: the one answer to "is this run done?" (the store's, the runner's,
        the plan's and the bank's)."""
        return self.status == "done"

    @classmethod
    def from_json(cls, obj: dict[str, Any], where: Path | None = None) -> Manifest:
        obj = dict(obj)
        if LAST_CHECKPOINT in obj:
            obj["checkpoint_stats"] = obj.pop(LAST_CHECKPOINT)
        names = {f.name for f in dataclasses.fields(cls)} - {"extra", "dir"}
        known = {k: v for k, v in obj.items() if k in names}
        missing = [k for k in REQUIRED if k not in known]
        if missing:
            where_ = f"{where / MANIFEST}" if where is not None else "manifest"
            raise RunFailure(f"{where_}: corrupt manifest (no {', '.join(missing)})")
        if known.get("reading") is None:
            known.pop("reading", None)
        known["counters"] = Counters.from_json(known.get("counters"))
        known["spec"] = _spec_of(known.get("spec"), where)
        extra = {k: v for k, v in obj.items() if k not in names}
        return cls(**known, extra=extra, dir=where)

    def cpus(self) -> list[str]:
        """The CPUs its sessions ran on, each once, first first ([] before sessions)."""
        return list(dict.fromkeys(str(s.get("cpu", "?")) for s in self.sessions))

    def to_json(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out.pop("dir")
        out["spec"] = {} if self.spec is None else to_dict(self.spec)
        out["counters"] = self.counters.to_json()
        out[LAST_CHECKPOINT] = out.pop("checkpoint_stats")
        if out["files"] is None:  # a run in progress, or one finished before hashes existed
            del out["files"]
        if out["rates"] is None:  # likewise: written when a run finishes
            del out["rates"]
        return out | out.pop("extra")

    def run_spec(self) -> RunSpec:
        """The spec, for a manifest that must have one (every manifest the engine wrote)."""
        if self.spec is None:
            raise RunFailure(f"{self.dir or self.run_id}: its manifest holds no spec")
        return self.spec

    @property
    def episodes(self) -> int:
        return self.counters.episode

    @property
    def threads(self) -> Any:
        """The torch threads the run computes with (as it started), or '?'."""
        return (self.arithmetic or {}).get("torch_threads", self.torch_threads or "?")


class RunDir:
    """One run's directory: every path in it and every read and write of its files."""

    def __init__(self, path: str | Path | RunDir) -> None:
        self.path: Path = path.path if isinstance(path, RunDir) else Path(path)

    def __repr__(self) -> str:
        return f"RunDir({str(self.path)!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, RunDir) and other.path == self.path

    def __hash__(self) -> int:
        return hash(self.path)

    @property
    def name(self) -> str:
        return self.path.name

    # -- paths ----------------------------------------------------------------------
    @property
    def episodes_path(self) -> Path:
        return self.path / EPISODES

    @property
    def steps_path(self) -> Path:
        return self.path / STEPS

    @property
    def manifest_path(self) -> Path:
        return self.path / MANIFEST

    @property
    def snapshots_dir(self) -> Path:
        return self.path / SNAPSHOTS

    def snapshot_path(self, name: str) -> Path:
        return self.snapshots_dir / f"{name}.pt"

    @property
    def checkpoint(self) -> Path:
        return self.path / CHECKPOINT

    @property
    def checkpoint_prev(self) -> Path:
        return self.path / CHECKPOINT_PREV

    def checkpoints(self) -> tuple[Path, Path]:
        """The checkpoint files, newest first: the order to try them in."""
        return self.checkpoint, self.checkpoint_prev

    def finished_files(self) -> list[Path]:
        """What a finished run keeps (export copies these and the snapshots)."""
        return [self.episodes_path, self.steps_path, self.manifest_path]

    def lock(self) -> RunLock:
        return RunLock(self.path)

    # -- reads ----------------------------------------------------------------------
    def manifest(self) -> Manifest | None:
        if not self.manifest_path.exists():
            return None
        try:
            obj = json.loads(self.manifest_path.read_text())
        except json.JSONDecodeError:
            raise RunFailure(f"{self.manifest_path}: corrupt manifest (not valid JSON)") from None
        return Manifest.from_json(obj, self.path)

    def is_done(self) -> bool:
        m = self.manifest()
        return m is not None and m.is_done

    def has_rows(self) -> bool:
        return self.episodes_path.exists()

    def episodes(self) -> pd.DataFrame:
        """Every episode row of the run, training and evaluation (column ``kind``)."""
        df = files.read_parquet(self.episodes_path)
        return EpisodeRow.backfill(df)

    def steps(self) -> pd.DataFrame:
        if not self.steps_path.exists():
            return pd.DataFrame(columns=StepRow.columns())
        return files.read_parquet(self.steps_path)

    def snapshots(self) -> list[Path]:
        return sorted(self.snapshots_dir.glob("*.pt")) if self.snapshots_dir.is_dir() else []

    # -- writes ---------------------------------------------------------------------
    def record(self, manifest: Manifest) -> None:
        """Write the run's manifest (atomically)."""
        files.write_json(self.manifest_path, manifest.to_json())

    def write_rows(self, rows: list[dict[str, Any]], step_rows: list[dict[str, Any]]) -> None:
        files.write_table(self.episodes_path, rows, EpisodeRow.SCHEMA)
        files.write_table(self.steps_path, step_rows, StepRow.SCHEMA)

    def write_snapshot(self, name: str, data: bytes) -> None:
        files.write_bytes(self.snapshot_path(name), data)

    def remove_partial_files(self) -> list[Path]:
        return files.remove_partial_files(self.path)


class Store:
    """A results directory: runs/<run id>/ per run."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.runs = self.root / "runs"

    # -- setup ----------------------------------------------------------------------
    def ensure_writable(self, flag: str = "--results-dir") -> None:
        """Create the store, or say plainly why it cannot be used (naming ``flag``, the
        option that gave its path)."""
        if self.root.exists() and not self.root.is_dir():
            raise UsageError(f"{flag} {self.root}: is a file, not a directory")
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(f"{flag} {self.root}: cannot be created ({exc.strerror})") from None
        if not os.access(self.runs, os.W_OK):
            raise UsageError(f"{flag} {self.root}: is not writable")
        meta = self.root / "store.json"
        if meta.exists():
            self.check_schema()
        else:
            files.write_json(meta, {"schema_version": SCHEMA_VERSION, "tool": "practicecli"})

    def check_schema(self) -> None:
        """Refuse a results dir that is a file (usage) or a store this version cannot read."""
        if self.root.exists() and not self.root.is_dir():
            raise UsageError(f"--results-dir {self.root}: is a file, not a directory")
        meta = self.root / "store.json"
        if not meta.exists():
            return
        try:
            version = int(json.loads(meta.read_text())["schema_version"])
        except (ValueError, KeyError, json.JSONDecodeError):
            raise RunFailure(f"{meta}: unreadable store metadata") from None
        if version > SCHEMA_VERSION:
            raise RunFailure(
                f"{self.root} was written by a newer practicecli (store schema {version}, "
                f"this version reads up to {SCHEMA_VERSION}); upgrade practicecli"
            )

    # -- runs -----------------------------------------------------------------------
    def run_dir(self, spec: RunSpec, seed: int) -> RunDir:
        return RunDir(self.runs / run_id(spec, seed))

    def run_dirs(self) -> list[RunDir]:
        """Every run directory, by name."""
        if not self.runs.is_dir():
            return []
        return [
            RunDir(d)
            for d in sorted(self.runs.iterdir())
            if d.is_dir() and not d.name.startswith((".", "_"))
        ]

    def manifests(self) -> list[Manifest]:
        """Every run's manifest (``Manifest.dir`` says where), by run directory name."""
        return [m for d in self.run_dirs() if (m := d.manifest()) is not None]

    def find_runs(
        self, spec: RunSpec, seeds: list[int] | None = None, status: str = "done"
    ) -> list[Manifest]:
        want = spec.config_hash
        return [
            m
            for m in self.manifests()
            if m.config_hash == want and m.status == status and (seeds is None or m.seed in seeds)
        ]


# -- locks ---------------------------------------------------------------------------


class RunLock:
    """An exclusive ``flock`` on ``<run dir>/_lock``, so two processes never run one run.

    The kernel drops the lock when its holder dies (even by SIGKILL), so a crash
    never leaves a run locked. The file says who holds it (pid, host, since).
    """

    def __init__(self, run_dir: Path) -> None:
        self.path = run_dir / LOCK
        self._fh: Any = None

    def acquire(self, wait: bool = False) -> bool:
        """Take the lock; False if another process holds it and ``wait`` is off."""
        import fcntl

        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+")  # noqa: SIM115 (held open while the run goes on)
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            fh.close()
            return False
        fh.seek(0)
        fh.truncate()
        holder = {"pid": os.getpid(), "host": socket.gethostname(), "since": provenance.now()}
        fh.write(json.dumps(holder) + "\n")
        fh.flush()
        self._fh = fh
        return True

    def release(self) -> None:
        if self._fh is not None:
            import fcntl

            fcntl.flock(self._fh, fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None

    def holder(self) -> dict[str, Any] | None:
        """Who holds the lock now, or None if nobody does."""
        import fcntl

        if not self.path.exists():
            return None
        with open(self.path, "a+") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.seek(0)
                try:
                    return json.loads(fh.read() or "{}")  # type: ignore[no-any-return]
                except json.JSONDecodeError:
                    return {}
            fcntl.flock(fh, fcntl.LOCK_UN)
            return None


def describe_holder(holder: dict[str, Any]) -> str:
    pid, host, since = (holder.get(k, "?") for k in ("pid", "host", "since"))
    return f"pid {pid} on {host} since {since}"
