"""The layout rules of the package (issue 18), checked: anyone can run it.

    python benchmarks/layout_check.py

- no module over 450 lines;
- ``practicecli.engine`` imported only by the executors and the benchmarks;
- the run directory's file names spelled in one module (store.py).
Prints each rule with what breaks it; exit 1 if any does.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "practicecli"
MAX_LINES = 450
ENGINE_USERS = {"executors.py", "bench.py", "bench_memory.py", "bench_update.py", "engine.py"}
# a run directory's file names as string literals (not methods such as read_manifest)
NAMES = re.compile(r"[\"'](_checkpoint|_manifest|_snapshots|_steps\.parquet|episodes\.parquet)")


def main() -> None:
    files = sorted(PKG.rglob("*.py"))
    long = [(f, n) for f in files if (n := len(f.read_text().splitlines())) > MAX_LINES]
    engine = [
        f
        for f in files
        if f.name not in ENGINE_USERS
        and re.search(
            r"^\s*(from practicecli\.engine import|from practicecli import .*\bengine\b)",
            f.read_text(),
            re.M,
        )
    ]
    spelled = sorted({f.name for f in files if NAMES.search(f.read_text())})
    ok = True
    print(
        f"modules over {MAX_LINES} lines: "
        + (", ".join(f"{f.relative_to(PKG)} ({n})" for f, n in long) or "none")
    )
    print(
        "engine imported outside the executors and benchmarks: "
        + (", ".join(str(f.relative_to(PKG)) for f in engine) or "none")
    )
    print(f"run-directory file names spelled in: {', '.join(spelled)}")
    ok = not long and not engine and spelled == ["store.py"]
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
