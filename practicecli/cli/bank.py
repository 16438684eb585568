"""`practice export` and `practice import`: bank finished runs in another store (or
their scalars for TensorBoard) and combine stores. Each command parses, calls
practicecli.results.bank / practicecli.results.tblog, and renders."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from practicecli.cli.common import (
    ResultsDir,
    app,
    existing_store,
    handle,
    out,
)
from practicecli.errors import UsageError
from practicecli.results import store


@app.command("export", short_help="Copy finished runs, without checkpoints, to another store.")
@handle
def export_runs(
    what: Annotated[
        str,
        typer.Argument(
            metavar="[WHAT]", help="store (default): bank the runs; tensorboard: their scalars."
        ),
    ] = "store",
    to: Annotated[Path, typer.Option("--to", help="The directory to write into.")] = Path(),
    results_dir: ResultsDir = Path("results"),
    snapshots: Annotated[
        str,
        typer.Option(
            "--snapshots",
            help="conv (conv layers only), figures (conv layers of the runs an activation "
            "figure draws, none of the others), all or none.",
        ),
    ] = "conv",
    env: Annotated[
        list[str] | None,
        typer.Option("--env", help="Only the runs of these environments (repeatable)."),
    ] = None,
) -> None:
    """Copy every finished run, without checkpoints, into another store (banked
    evidence): rows, step logs, manifests, snapshots. A run already there with the same
    rows is skipped; one with different rows is refused (exit 1) and nothing is written.
    `practice export tensorboard --to DIR` writes every run's scalars for TensorBoard."""
    from practicecli.results import bank

    if what not in ("store", "tensorboard"):
        raise UsageError(f"export {what}: unknown (valid: store, tensorboard)")
    if to == Path():
        raise UsageError("export: --to DIR is required (the directory to write into)")
    src = existing_store(results_dir, "--results-dir")
    if what == "tensorboard":
        from practicecli.results import tblog

        for name, happened in tblog.export(src, to):
            out.print(f"{name}: {happened}", markup=False)
        out.print(f"wrote TensorBoard scalars to {to} (tensorboard --logdir {to})", markup=False)
        return
    if to.resolve() == src.root.resolve():
        raise UsageError(f"--to {to}: is the --results-dir itself; choose another directory")
    from practicecli.specs.config import ENVS

    for e in env or []:
        if e not in ENVS:
            raise UsageError(f"--env {e}: unknown (valid: {', '.join(ENVS)})")
    from practicecli.thesis.experiments import snapshot_keys

    mode: bank.SnapshotMode = snapshots  # type: ignore[assignment]  # checked by copy_runs
    report = bank.copy_runs([src], store.Store(to), mode, "--to", env or None, snapshot_keys())
    _print_copy(report, f"exported to {to}")


@app.command("import", short_help="Add the finished runs of other stores to this one.")
@handle
def import_runs(
    sources: Annotated[
        list[Path], typer.Argument(metavar="STORE", help="Stores to import (exported or not).")
    ],
    results_dir: ResultsDir = Path("results"),
) -> None:
    """Add the finished runs of other stores to this one. A run already here with the
    same rows is skipped; one with different rows is refused (exit 1, naming both) and
    nothing is written."""
    from practicecli.results import bank

    srcs = [existing_store(p, "import") for p in sources]
    dest = store.Store(results_dir)
    for s in srcs:
        if s.root.resolve() == dest.root.resolve():
            raise UsageError(f"import {s.root}: is the --results-dir itself")
    _print_copy(bank.copy_runs(srcs, dest), f"imported into {results_dir}")


def _print_copy(report: Any, what: str) -> None:
    out.print(
        f"{what}: {len(report.copied)} runs copied, {len(report.identical)} already there "
        f"with identical rows",
        markup=False,
        soft_wrap=True,
    )
    if report.unfinished:
        names = ", ".join(report.unfinished)
        out.print(f"not copied (unfinished): {names}", markup=False, soft_wrap=True)


@app.command("verify", short_help="Check finished runs' files against their sha256 hashes.")
@handle
def verify(
    results_dir: ResultsDir = Path("results"),
    record_missing: Annotated[
        bool,
        typer.Option(
            "--record-missing",
            help="Record the file hashes of finished runs whose manifests have none "
            "(written before hashes were recorded): only for a store you trust as it is.",
        ),
    ] = False,
) -> None:
    """Check every finished run's files against the sha256 hashes in its manifest: names
    any missing, changed or extra file, a symlink or special file, a manifest whose spec
    does not hash to its config_hash (exit 1). Runs in progress are skipped."""
    from practicecli.errors import RunFailure
    from practicecli.results import integrity

    src = existing_store(results_dir, "--results-dir")
    runs = [d for d in src.run_dirs() if d.is_done()]
    if record_missing:
        n = sum(integrity.record_missing(d) for d in runs)
        out.print(f"recorded the file hashes of {n} runs in {results_dir}", markup=False)
    problems = [p for d in runs for p in integrity.verify_run(d)]
    if problems:
        for p in problems[:-1]:
            out.print(p, markup=False, soft_wrap=True)
        raise RunFailure(f"{problems[-1]} ({len(problems)} problems in {len(runs)} runs)")
    out.print(
        f"verified {len(runs)} finished runs in {results_dir}: every file matches", markup=False
    )
