"""Refactoring must not change results: a smoke run of every method, made by an older
commit and by this checkout, must give identical rows.

    python benchmarks/rows_unchanged.py 138b93b
    python benchmarks/rows_unchanged.py 633857c --default-reading  # a commit after the readings

Runs maze8 base, one-step, iterative (fig5.10) and breakout's four methods (fig5.13) at the
smoke profile under the `literal` reading (what every older commit ran) and at the
smoke maze cap older commits had (before 286f6a0; a later commit at today's), with one
torch thread, once from a `git worktree` of
the commit and once from this checkout, then compares every column the two share of
episodes.parquet and _steps.parquet. ``--default-reading`` runs this checkout under its
default reading instead, for a commit whose default is the same (633857c, the paper
runs' code, is one; its smoke maze cap is still the old one).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent


# Smoke maze8 games were cut from 40 moves to 20 at 286f6a0 (a budget, not behaviour):
# this checkout plays them at the old cap, whose specs hash as older commits' did.
OLD_SMOKE_MAZE_CAP = "env.max_episode_steps=40"
CAP_COMMIT = "286f6a0"


def has_new_cap(commit: str) -> bool:
    """Whether ``commit`` already plays smoke maze8 games at the new cap (286f6a0 or later)."""
    r = subprocess.run(["git", "merge-base", "--is-ancestor", CAP_COMMIT, commit], cwd=ROOT)
    return r.returncode == 0


def run(
    code: Path, results: Path, new: bool, reading: list[str] | None = None, old_cap: bool = True
) -> None:
    common = ["--profile", "smoke", "--device", "cpu", "--workers", "1",
              "--threads-per-run", "1", "--results-dir", str(results)]  # fmt: skip
    maze = ["fig5.10", "--env", "maze8", "--method", "base", "--method", "one-step",
            "--method", "iterative"]  # fmt: skip
    atari = ["fig5.13", "--env", "breakout", "--method", "base", "--method", "one-step",
             "--method", "iterative", "--method", "shared"]  # fmt: skip
    extra = (["--reading", "literal"] if reading is None else reading) if new else []
    env = {**os.environ, "PYTHONPATH": str(code)}
    cap = ["--set", OLD_SMOKE_MAZE_CAP] if new and old_cap else []
    for what, more in ((maze, cap), (atari, [])):
        cmd = [sys.executable, "-m", "practicecli", "run", *what, *common, *extra, *more]
        subprocess.run(cmd, check=True, env=env, capture_output=True, cwd=code)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("commit")
    ap.add_argument("--default-reading", action="store_true",
                    help="this checkout under its default reading, not literal")  # fmt: skip
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="rows-unchanged-"))
    old = work / "old"
    subprocess.run(["git", "worktree", "add", "-q", str(old), args.commit], cwd=ROOT, check=True)
    try:
        run(old, work / "R-old", new=False)
        run(ROOT, work / "R-new", new=True, reading=[] if args.default_reading else None,
            old_cap=not has_new_cap(args.commit))  # fmt: skip
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(old)], cwd=ROOT)
    report = {}
    for d in sorted((work / "R-old" / "runs").iterdir()):
        other = work / "R-new" / "runs" / d.name
        for name in ("episodes.parquet", "_steps.parquet"):
            a, b = pd.read_parquet(d / name), pd.read_parquet(other / name)
            # `reading` is a label: "custom" here, for the --set cap
            cols = [c for c in a.columns if c in b.columns and c != "reading"]
            report[f"{d.name}/{name}"] = bool(a[cols].equals(b[cols])) and len(a) > 0
    print(json.dumps({"commit": args.commit, "identical": all(report.values()), "files": report},
                     indent=2))  # fmt: skip


if __name__ == "__main__":
    main()
