"""`practice status`: what every run directory of a store holds, in words: done,
running (and who holds it), interrupted (by which signal, or killed) and where it
resumes, or failed with its error. The wording lives here; the facts come from
``store.RunDir`` (manifest, lock, checkpoint) and ``methods`` (the position)."""

from __future__ import annotations

import collections
from pathlib import Path
from typing import Any

from practicecli.cli.common import (
    FormatOpt,
    ResultsDir,
    app,
    check_format,
    emit_table,
    fmt_duration,
    handle,
    out,
)
from practicecli.errors import RunFailure
from practicecli.results import store
from practicecli.run import costs
from practicecli.specs.methods import build_schedule, describe_position


def run_state(run_dir: store.RunDir, table: dict[str, Any] | None = None) -> dict[str, Any]:
    """One run directory as a row of ``practice status``; with rates (``table``, as
    ``costs.rates`` gives them), an unfinished run's row has ``left_s``: what is left of
    it from its saved position, estimated as `practice run` would (None where a rate is
    missing)."""
    row: dict[str, Any] = {"run": run_dir.name, "episodes": None, "updated": None}
    holder = run_dir.lock().holder()
    try:
        m = run_dir.manifest()
    except RunFailure as exc:
        return row | {"state": "corrupt", "detail": str(exc)}
    where = ""
    if m is not None:
        c = m.counters
        row |= {"episodes": c.episode, "updated": m.updated}
        row |= {"env": m.env, "method": m.method, "seed": m.seed}
        row |= {"profile": m.profile, "reading": m.reading}
        try:
            spec = m.run_spec()
            where = describe_position(build_schedule(spec), c.phase, c.phase_progress)
            if table is not None and m.status != "failed" and not m.is_done:
                left = costs.estimate_seconds(spec, c.phase, c.phase_progress, table)
                row["left_s"] = None if left is None else round(left)
        except (RunFailure, KeyError, TypeError, ValueError):
            where = f"phase {c.phase}"
        ckpt = m.checkpoint_stats
        if ckpt and run_dir.checkpoint.exists():
            took = f", {ckpt['seconds']:.1f} s" if "seconds" in ckpt else ""
            row["checkpoint"] = f"{ckpt['bytes'] / 1e6:.1f} MB{took}"
    if holder is not None:
        saved = f"saved at {where}" if m is not None else "nothing saved yet"
        state, detail = "running", f"{store.describe_holder(holder)}; {saved}"
    elif m is None:
        state, detail = "started", "killed before anything was saved; reruns from scratch"
    elif m.is_done:
        on = f" on {' and '.join(m.cpus())}" if m.sessions else ""
        state, detail = "done", f"{m.wall_s:.0f} s of wall time{on}"
    elif m.status == "failed":
        state, detail = "failed", str(m.error)
    elif m.status == "interrupted":
        state, detail = "interrupted", f"by {m.error}; resumes there"
    else:  # "running" in the manifest, but nobody holds the lock: killed
        state, detail = "interrupted", f"process gone (killed?); resumes from {where}"
    return row | {"state": state, "detail": detail}


def run_states(results: store.Store) -> list[dict[str, Any]]:
    """Every run directory of the store, by name, as ``run_state`` rows, what is left of
    each unfinished run estimated at the rates `practice run` would use (this machine's,
    or its CPU's runs in the store: an unfinished run's own clock counts)."""
    dirs = results.run_dirs()
    table = costs.rates(results) if dirs else None  # a corrupt manifest gives no rate
    return [run_state(d, table) for d in dirs]


def _minute(stamp: str | None) -> str:
    """A manifest's ISO time stamp (UTC) to the minute, "YYYY-MM-DD HH:MM"; "-" if none."""
    return "-" if not stamp else stamp[:16].replace("T", " ")


@app.command(short_help="Every run in the store: done, running, interrupted, failed.")
@handle
def status(results_dir: ResultsDir = Path("results"), fmt: FormatOpt = "table") -> None:
    """Every run in the store: done, running (with its lock holder), interrupted, failed."""
    check_format(fmt)
    results = store.Store(results_dir)
    results.check_schema()
    states = run_states(results)
    if not states and fmt != "json":
        out.print(f"no runs in {results_dir} (`practice run TARGET` makes them)")
        return
    headers = ["run", "profile, reading", "state", "episodes", "checkpoint", "left (est.)",
               "updated (UTC)", "detail"]  # fmt: skip
    body = [
        [
            r["run"],
            f"{r['profile']}, {r['reading']}" if "profile" in r else "-",
            r["state"],
            "-" if r["episodes"] is None else str(r["episodes"]),
            r.get("checkpoint", "-"),
            fmt_duration(r["left_s"]) if r.get("left_s") is not None else "-",
            _minute(r["updated"]),
            r["detail"],
        ]
        for r in states
    ]
    emit_table(f"Runs in {results_dir}", headers, body, fmt, records=states, overflow="fold")
    if fmt == "table":
        counts = collections.Counter(r["state"] for r in states)
        out.print(", ".join(f"{n} {k}" for k, n in counts.items()))
