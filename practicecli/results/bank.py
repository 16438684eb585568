"""Banked evidence: finished runs copied between stores, without their checkpoints.

``export`` copies every finished run of a store into another directory (a store of its
own: ``pandas.read_parquet("<dir>/runs")`` reads it, and ``--results-dir <dir>`` plots
from it): episode rows, step logs, manifests and snapshots (conv layers only unless
asked; ``figures`` keeps them only for the runs an activation figure draws). ``import``
adds runs from such directories to a working store. Both skip a run already present
with identical rows and refuse, before writing anything, a run whose rows differ: two
runs with one identity and different rows mean different code or arithmetic, and
neither may silently replace the other.
"""

from __future__ import annotations

import io
import os
import shutil
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pandas as pd
import torch

from practicecli.errors import RunFailure, UsageError
from practicecli.results import files, integrity, store

SnapshotMode = Literal["conv", "figures", "all", "none"]
SNAPSHOT_MODES = ("conv", "figures", "all", "none")
CONV_PREFIXES = ("conv1.", "conv2.", "conv3.")


@dataclass(frozen=True)
class CopyReport:
    copied: list[str]  # run ids written
    identical: list[str]  # already there with the same rows: skipped
    unfinished: list[str]  # not done in the source: not copied


def _finished(src: store.Store) -> list[store.RunDir]:
    return [d for d in src.run_dirs() if d.is_done()]


def _same_rows(a: store.RunDir, b: store.RunDir) -> bool:
    """Whether two runs' episode rows are identical (values and order)."""
    x = pd.read_parquet(a.episodes_path)
    y = pd.read_parquet(b.episodes_path)
    return list(x.columns) == list(y.columns) and x.equals(y)


def _snapshot_bytes(path: Path, mode: SnapshotMode) -> bytes:
    if mode == "all":
        return path.read_bytes()
    snap = files.load_snapshot(path)
    for net in ("q", "practice"):
        if net in snap:
            snap[net] = {k: v for k, v in snap[net].items() if k.startswith(CONV_PREFIXES)}
    buf = io.BytesIO()
    torch.save(snap, buf)
    return buf.getvalue()


def _env_of(run: store.RunDir) -> str | None:
    m = run.manifest()
    return None if m is None else m.env


def _run_mode(
    m: store.Manifest, mode: SnapshotMode, drawn: Collection[tuple[str, str]]
) -> SnapshotMode:
    """The snapshot mode of one run: ``figures`` is ``conv`` for a run whose (env, method)
    is in ``drawn`` and ``none`` for the rest."""
    if mode != "figures":
        return mode
    return "conv" if (m.env, m.method) in drawn else "none"


def copy_runs(
    sources: list[store.Store],
    dest: store.Store,
    snapshots: SnapshotMode = "all",
    dest_flag: str = "--results-dir",
    envs: list[str] | None = None,
    drawn: Collection[tuple[str, str]] = (),
) -> CopyReport:
    """Copy the finished runs of ``sources`` into ``dest`` (see the module docstring);
    ``dest_flag`` is the option that named ``dest``, for the error if it cannot be written.
    ``drawn``: the (env, method) pairs whose snapshots a figure reads, for ``figures``.

    Every conflict is found before anything is written; each run is written into a
    hidden directory and renamed into place, so a crash leaves no half-copied run.
    """
    if snapshots not in SNAPSHOT_MODES:
        raise UsageError(f"--snapshots {snapshots}: unknown (valid: {', '.join(SNAPSHOT_MODES)})")
    todo: dict[str, store.RunDir] = {}
    identical: list[str] = []
    unfinished: list[str] = []
    for src in sources:
        src.check_schema()
        for run in src.run_dirs():  # a shared store is data: refuse anything but plain files
            integrity.check_run_dir(run)
        done = [d for d in _finished(src) if envs is None or _env_of(d) in envs]
        for run in done:  # verified before anything is copied
            problems = [p for p in integrity.verify_run(run) if "no file hashes" not in p]
            if problems:
                raise RunFailure(f"{problems[0]}; nothing was copied")
        unfinished += [
            m.run_id for m in src.manifests() if not m.is_done and (envs is None or m.env in envs)
        ]
        for run in done:
            there = store.RunDir(dest.runs / run.name)
            if run.name in todo:
                if not _same_rows(todo[run.name], run):
                    raise RunFailure(
                        f"{run.path} and {todo[run.name].path}: the same run with different rows; "
                        "import one of them"
                    )
                continue
            if there.path.exists():
                if not there.is_done():
                    raise RunFailure(
                        f"{there.path} exists unfinished; finish it (`practice run`) or remove "
                        f"it before copying {run.path}"
                    )
                if not _same_rows(there, run):
                    raise RunFailure(
                        f"{run.path} conflicts with {there.path}: the same run (config and seed) "
                        "with different rows; nothing was copied"
                    )
                identical.append(run.name)
                continue
            todo[run.name] = run
    if todo:
        dest.ensure_writable(dest_flag)
    # Every run is staged in one hidden directory and renamed into place only when all
    # are written: a copy that fails leaves the destination as it was.
    staging = dest.runs / f".copy-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    try:
        for name, run in todo.items():
            tmp = store.RunDir(staging / name)
            for f in (run.episodes_path, run.steps_path):
                if f.exists():
                    files.write_bytes(tmp.path / f.name, f.read_bytes())
            manifest = run.manifest()
            assert manifest is not None
            mode = _run_mode(manifest, snapshots, drawn)
            if mode != "none":
                for snap in run.snapshots():
                    tmp.write_snapshot(snap.stem, _snapshot_bytes(snap, mode))
            manifest.files = integrity.file_hashes(tmp)  # of the files as copied
            tmp.record(manifest)
        for name in todo:
            (staging / name).rename(dest.runs / name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return CopyReport(sorted(todo), sorted(identical), sorted(set(unfinished)))
