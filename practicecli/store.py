"""The results store: the one module that reads and writes run files.

Layout under ``<results-dir>``::

    store.json                       schema version of the store
    runs/<run id>/episodes.parquet   per-episode rows (SPEC.md's contract)
    runs/<run id>/_manifest.json     resolved spec, versions, git commit, status, timings
    runs/<run id>/_steps.parquet     step-level logs (ε, losses)
    runs/<run id>/_checkpoint.pt     everything needed to continue the run
    runs/<run id>/_snapshots/*.pt    torso weights at phase ends (activation figures)
    runs/<run id>/_lock              held (flock) by the process running it: pid, host

pyarrow's dataset discovery skips names starting with ``_`` or ``.``, so
``pandas.read_parquet("<results-dir>/runs")`` reads exactly the episode rows of
every run. Every file is written to a temporary ``.name`` first, fsynced, then
renamed into place, so a crash leaves either the old file or the new one.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import os
import platform
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from practicecli.config import RunSpec, from_dict
from practicecli.errors import RunFailure, UsageError

SCHEMA_VERSION = 1

# The files of a run directory.
EPISODES = "episodes.parquet"
STEPS = "_steps.parquet"
MANIFEST = "_manifest.json"
SNAPSHOTS = "_snapshots"
CHECKPOINT = "_checkpoint.pt"  # and its ".sha256" (practicecli.checkpoints)
CHECKPOINT_PREV = "_checkpoint.prev.pt"
LOCK = "_lock"

EPISODE_SCHEMA = pa.schema(
    [
        ("env", pa.string()),
        ("method", pa.string()),
        ("config_hash", pa.string()),
        ("seed", pa.int64()),
        ("episode", pa.int64()),  # RL episode index, from 0
        ("env_step", pa.int64()),  # RL env steps at the end of the episode
        ("env_interactions", pa.int64()),  # RL steps + practice collection steps
        ("return", pa.float64()),  # undiscounted return of the episode
        ("length", pa.int64()),  # env steps in the episode
        ("epsilon", pa.float64()),  # ε used during the episode (its last step)
        ("phase", pa.int64()),  # index of the schedule phase the episode ended in
        ("terminated", pa.bool_()),  # reached a terminal state (maze: the goal)
        ("reading", pa.string()),  # the reading of the open settings (`practice readings`)
        ("kind", pa.string()),  # train (ε-greedy, learned from) or eval (greedy, eval.*)
    ]
)

STEP_SCHEMA = pa.schema(
    [
        ("kind", pa.string()),  # "rl" or "practice"
        ("phase", pa.int64()),
        ("env_step", pa.int64()),
        ("grad_step", pa.int64()),  # gradient steps of this kind so far
        ("loss", pa.float64()),  # mean loss over the logging interval
        ("epsilon", pa.float64()),
    ]
)


def run_id(spec: RunSpec, seed: int) -> str:
    return f"{spec.env.id}-{spec.method}-{spec.config_hash}-s{seed}"


class Store:
    """A results directory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.runs = self.root / "runs"

    # -- setup ----------------------------------------------------------------------
    def ensure_writable(self) -> None:
        """Create the store, or say plainly why it cannot be used."""
        if self.root.exists() and not self.root.is_dir():
            raise UsageError(f"--results-dir {self.root}: is a file, not a directory")
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(
                f"--results-dir {self.root}: cannot be created ({exc.strerror})"
            ) from None
        if not os.access(self.runs, os.W_OK):
            raise UsageError(f"--results-dir {self.root}: is not writable")
        meta = self.root / "store.json"
        if meta.exists():
            self.check_schema()
        else:
            write_json(meta, {"schema_version": SCHEMA_VERSION, "tool": "practicecli"})

    def check_schema(self) -> None:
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

    # -- paths ----------------------------------------------------------------------
    def run_dir(self, spec: RunSpec, seed: int) -> Path:
        return self.runs / run_id(spec, seed)

    # -- manifests ------------------------------------------------------------------
    def read_manifest(self, run_dir: Path) -> dict[str, Any] | None:
        path = run_dir / MANIFEST
        if not path.exists():
            return None
        try:
            return json.loads(path.read_text())  # type: ignore[no-any-return]
        except json.JSONDecodeError:
            raise RunFailure(f"{path}: corrupt manifest (not valid JSON)") from None

    def manifests(self) -> list[dict[str, Any]]:
        """Every run's manifest, with its directory under key ``dir``."""
        out: list[dict[str, Any]] = []
        if not self.runs.is_dir():
            return out
        for d in sorted(self.runs.iterdir()):
            if d.is_dir() and not d.name.startswith((".", "_")):
                m = self.read_manifest(d)
                if m is not None:
                    m["dir"] = str(d)
                    out.append(m)
        return out

    def find_runs(
        self, spec: RunSpec, seeds: list[int] | None = None, status: str = "done"
    ) -> list[dict[str, Any]]:
        want = spec.config_hash
        out = []
        for m in self.manifests():
            if m.get("config_hash") != want or m.get("status") != status:
                continue
            if seeds is not None and m.get("seed") not in seeds:
                continue
            out.append(m)
        return out

    def run_states(self) -> list[dict[str, Any]]:
        """What every run directory holds, for ``practice status``: done, running (and
        who holds it), interrupted (by which signal, or killed) and where it resumes,
        or failed with its error."""
        from practicecli.methods import build_schedule, describe_position

        out: list[dict[str, Any]] = []
        if not self.runs.is_dir():
            return out
        for d in sorted(p for p in self.runs.iterdir() if p.is_dir()):
            if d.name.startswith((".", "_")):
                continue
            row: dict[str, Any] = {"run": d.name, "episodes": None, "updated": None}
            holder = RunLock(d).holder()
            try:
                m = self.read_manifest(d)
            except RunFailure as exc:
                out.append(row | {"state": "corrupt", "detail": str(exc)})
                continue
            where = ""
            if m is not None:
                c = m.get("counters", {})
                row |= {"episodes": c.get("episode"), "updated": m.get("updated")}
                row |= {k: m.get(k) for k in ("env", "method", "seed", "profile")}
                try:
                    where = describe_position(
                        build_schedule(spec_of(m)), c.get("phase", 0), c.get("phase_progress", 0)
                    )
                except (KeyError, TypeError, ValueError):
                    where = f"phase {c.get('phase', '?')}"
                ckpt = m.get("last_checkpoint") or {}
                if ckpt and (d / CHECKPOINT).exists():
                    row["checkpoint"] = f"{ckpt['bytes'] / 1e6:.1f} MB, {ckpt['seconds']:.1f} s"
            status = None if m is None else m.get("status")
            if holder is not None:
                saved = f"saved at {where}" if m is not None else "nothing saved yet"
                state, detail = "running", f"{describe_holder(holder)}; {saved}"
            elif m is None:
                state, detail = "started", "killed before anything was saved; reruns from scratch"
            elif status == "done":
                state, detail = "done", f"{m.get('wall_s', 0):.0f} s of wall time"
            elif status == "failed":
                state, detail = "failed", str(m.get("error"))
            elif status == "interrupted":
                state, detail = "interrupted", f"by {m.get('error')}; resumes there"
            else:  # "running" in the manifest, but nobody holds the lock: killed
                state, detail = "interrupted", f"process gone (killed?); resumes from {where}"
            out.append(row | {"state": state, "detail": detail})
        return out

    # -- episode rows ----------------------------------------------------------------
    def episodes(self, run_dir: str | Path) -> pd.DataFrame:
        """Every episode row of a run, training and evaluation (column ``kind``)."""
        df = read_parquet(Path(run_dir) / EPISODES)
        # Rows written before readings and evaluation existed: literal, training.
        if "reading" not in df.columns:
            df["reading"] = "literal"
        if "kind" not in df.columns:
            df["kind"] = "train"
        return df

    def steps(self, run_dir: str | Path) -> pd.DataFrame:
        path = Path(run_dir) / STEPS
        if not path.exists():
            return pd.DataFrame(columns=STEP_SCHEMA.names)
        return read_parquet(path)


def read_parquet(path: Path) -> pd.DataFrame:
    try:
        return pq.read_table(path).to_pandas()
    except FileNotFoundError:
        raise RunFailure(f"{path}: missing") from None
    except (pa.ArrowInvalid, OSError) as exc:
        raise RunFailure(f"{path}: corrupt parquet file ({str(exc).splitlines()[0]})") from None


def spec_of(manifest: dict[str, Any]) -> RunSpec:
    return from_dict(manifest["spec"])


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
        holder = {"pid": os.getpid(), "host": socket.gethostname(), "since": _now()}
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


def remove_partial_files(run_dir: Path) -> list[Path]:
    """Temporary files of writes a kill interrupted (their holder is gone)."""
    gone = []
    for tmp in run_dir.glob(".*.tmp*"):
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
            gone.append(tmp)
    return gone


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


# -- atomic writes -------------------------------------------------------------------


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary ``.name`` beside ``path``; fsync and rename it on success."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        with contextlib.suppress(OSError):
            fd = os.open(path.parent, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_bytes(path: Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_json(path: Path, obj: Any) -> None:
    write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n").encode())


def write_table(path: Path, rows: list[dict[str, Any]], schema: pa.Schema) -> None:
    table = pa.Table.from_pylist(rows, schema=schema)
    buf = io.BytesIO()
    pq.write_table(table, buf)
    write_bytes(path, buf.getvalue())


def write_frame(path: Path, df: pd.DataFrame) -> None:
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    write_bytes(path, buf.getvalue())


def write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode())


def checksum(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def file_checksum(path: Path, chunk: int = 1 << 24) -> str:
    """sha256 of a file, read in 16 MB chunks (Atari checkpoints are gigabytes)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


# -- provenance ------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the code this process runs: read once, at the first manifest a
    process writes (asking again later would name whatever the checkout has moved to
    since, while the process keeps running the code it imported)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def versions() -> dict[str, str]:
    import gymnasium
    import numpy
    import torch

    from practicecli import __version__

    return {
        "practicecli": __version__,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": numpy.__version__,
        "gymnasium": gymnasium.__version__,
        "pandas": pd.__version__,
        "pyarrow": pa.__version__,
        "platform": platform.platform(),
    }
