"""A store is data, never code: what a run directory may hold, and its files' hashes.

A store may come from someone else (``practice import``, ``--results-dir`` on a shared
store, banked evidence in a repository). Two guards, both here:

- ``check_run_dir``: a run directory is a real directory whose entries are regular files
  (and the ``_snapshots`` directory) with plain names, each within ``MAX_FILE_BYTES`` and
  all within ``MAX_RUN_BYTES``: no symlink (which would make a copy read outside the
  store), no device file, fifo or socket, no name with ``..`` or a path separator, no
  file far beyond any real run's size. ``import`` and ``export`` refuse a run that fails,
  naming it, before anything is written.
- ``file_hashes`` and ``verify_run``: a finished run's manifest records the sha256 of each
  of its other files (``files``); ``practice verify`` checks every file against it and
  names any missing, changed or extra file, and checks the manifest's own spec against
  its content hash and its run id against the directory's name.

Snapshots and checkpoints are read with ``torch.load(weights_only=True)``: tensors and
plain values, nothing unpickled (``files.load_snapshot``, ``checkpoints.load``).
"""

from __future__ import annotations

import stat
from pathlib import Path

from practicecli.errors import RunFailure
from practicecli.results import files, store

MAX_FILE_BYTES = 256 * 2**20  # the largest real one: a full snapshot of maze16, ~70 MB
MAX_RUN_BYTES = 2**30  # everything a finished run keeps, checkpoints aside
SKIPPED = {store.CHECKPOINT, store.CHECKPOINT_PREV, store.LOCK}  # a run in progress's own


def _bad_name(name: str) -> bool:
    return name in ("", ".", "..") or "/" in name or "\\" in name or "\x00" in name


def _skipped(name: str) -> bool:
    """A run in progress's own file, its hash, or the write of one under way (a lane
    writing its checkpoint while a live store is exported)."""
    target = files.partial_target(name)
    return name in SKIPPED or name.endswith(".sha256") or (target is not None and target in SKIPPED)


def check_run_dir(run: store.RunDir) -> None:
    """Refuse (RunFailure, one line naming the path) a run directory that is anything but
    plain files in plain directories of a plausible size."""
    path = run.path
    if _bad_name(path.name) or ".." in path.name:
        raise RunFailure(f"{path}: refused, not a run directory name")
    mode = path.lstat().st_mode
    if stat.S_ISLNK(mode):
        raise RunFailure(f"{path}: refused, the run directory is a symlink")
    if not stat.S_ISDIR(mode):
        raise RunFailure(f"{path}: refused, not a directory")
    total = 0
    for entry in _walk(path):
        mode = entry.lstat().st_mode
        if stat.S_ISLNK(mode):
            raise RunFailure(f"{entry}: refused, a symlink (it could point outside the store)")
        if _bad_name(entry.name):
            raise RunFailure(f"{entry}: refused, a name with '..' or a path separator")
        if stat.S_ISDIR(mode):
            if entry.parent != path or entry.name != store.SNAPSHOTS:
                raise RunFailure(f"{entry}: refused, a directory no run has")
            continue
        if not stat.S_ISREG(mode):
            raise RunFailure(f"{entry}: refused, not a regular file (a device, fifo or socket)")
        size = entry.lstat().st_size
        if _skipped(entry.name):
            continue
        if size > MAX_FILE_BYTES:
            raise RunFailure(
                f"{entry}: refused, {size:,} bytes is far beyond any real run's file "
                f"(at most {MAX_FILE_BYTES:,})"
            )
        total += size
    if total > MAX_RUN_BYTES:
        raise RunFailure(f"{path}: refused, {total:,} bytes is beyond any real run's")


def _walk(path: Path) -> list[Path]:
    """Every entry under ``path``, without following symlinks."""
    out = []
    for entry in sorted(path.iterdir()):
        out.append(entry)
        if entry.is_dir() and not entry.is_symlink():
            out += _walk(entry)
    return out


def kept_files(run: store.RunDir) -> list[Path]:
    """The files a finished run keeps besides its manifest: rows, step log, snapshots."""
    out = [p for p in (run.episodes_path, run.steps_path) if p.exists()]
    return out + run.snapshots()


def file_hashes(run: store.RunDir) -> dict[str, str]:
    """sha256 of each kept file, by its path relative to the run directory."""
    return {p.relative_to(run.path).as_posix(): files.file_checksum(p) for p in kept_files(run)}


def verify_run(run: store.RunDir) -> list[str]:
    """What is wrong with a finished run's files, one line each ([] if nothing)."""
    try:
        check_run_dir(run)
        m = run.manifest()
    except RunFailure as exc:
        return [str(exc)]
    if m is None:
        return [f"{run.path}: no manifest"]
    problems = []
    if m.run_id != run.name:
        problems.append(f"{run.manifest_path}: run_id {m.run_id!r} is not the directory's name")
    if m.spec is None:  # a spec that does not build fails the manifest's read above
        problems.append(f"{run.manifest_path}: it holds no spec")
    elif m.spec.config_hash != m.config_hash:
        problems.append(f"{run.manifest_path}: its spec does not hash to its config_hash")
    if m.files is None:
        return [
            *problems,
            f"{run.path}: no file hashes in its manifest (written before they were "
            "recorded); `practice verify --record-missing` records them if you trust it",
        ]
    have = file_hashes(run)
    for name in sorted(set(m.files) - set(have)):
        problems.append(f"{run.path / name}: missing")
    for name in sorted(set(have) - set(m.files)):
        problems.append(f"{run.path / name}: extra (not in the manifest)")
    for name in sorted(set(have) & set(m.files)):
        if have[name] != m.files[name]:
            problems.append(f"{run.path / name}: changed (sha256 differs from the manifest's)")
    return problems


def record_missing(run: store.RunDir) -> bool:
    """Record the file hashes of a finished run whose manifest has none; whether it did."""
    m = run.manifest()
    if m is None or not m.is_done or m.files is not None:
        return False
    check_run_dir(run)
    m.files = file_hashes(run)
    run.record(m)
    return True
