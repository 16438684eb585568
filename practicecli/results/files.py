"""Atomic file writes and checked reads, for every file the package writes.

Every file is written to a temporary ``.name`` beside it first, fsynced, then renamed
into place, so a crash leaves either the old file or the new one, never half of one.
What a run directory holds, and where, is ``store.py``'s business; this module knows
no file names.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from practicecli.errors import RunFailure


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary ``.name`` beside ``path``; fsync and rename it on success."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(partial_name(path.name, os.getpid()))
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


def partial_name(name: str, pid: int) -> str:
    """The temporary that process ``pid`` writes ``name`` through: ``.name.tmp<pid>``."""
    return f".{name}.tmp{pid}"


_PARTIAL = re.compile(r"\.(.+)\.tmp[0-9]+")  # partial_name's names, and only those


def partial_target(name: str) -> str | None:
    """The file whose write under way ``name`` is (``atomic_path``'s temporary), else None."""
    m = _PARTIAL.fullmatch(name)
    return m.group(1) if m else None


def remove_partial_files(directory: Path) -> list[Path]:
    """Temporary files of writes a kill interrupted (their writer is gone); a file that
    only looks like one (``.notes.tmpX``) is someone else's and stays."""
    gone = []
    for tmp in sorted(directory.glob(".*")):
        if partial_target(tmp.name) is None:
            continue
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
            gone.append(tmp)
    return gone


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


def read_parquet(path: Path) -> pd.DataFrame:
    """A parquet file as a frame; a missing or corrupt file is a one-line RunFailure."""
    try:
        return pq.read_table(path).to_pandas()
    except FileNotFoundError:
        raise RunFailure(f"{path}: missing") from None
    except (pa.ArrowInvalid, OSError) as exc:
        raise RunFailure(f"{path}: corrupt parquet file ({str(exc).splitlines()[0]})") from None


def checksum(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def file_checksum(path: Path, chunk: int = 1 << 24) -> str:
    """sha256 of a file, read in 16 MB chunks (Atari checkpoints are gigabytes)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            h.update(block)
    return h.hexdigest()


def load_snapshot(path: Any) -> dict[str, Any]:
    """A snapshot's tensors and plain values, read with ``weights_only``: nothing in it is
    unpickled (a store may come from someone else); anything more is refused."""
    import pickle

    import torch

    try:
        snap: dict[str, Any] = torch.load(path, weights_only=True)
    except pickle.UnpicklingError as exc:
        raise RunFailure(
            f"{path}: refused, it holds more than tensors and plain values (a snapshot "
            "is data; nothing in it is unpickled)"
        ) from exc
    return snap
