"""The layout rules of the package (issue 18), checked: anyone can run it.

    python benchmarks/layout_check.py

- no module over 450 lines;
- ``practicecli.engine`` imported only by the runner (which the executors call) and
  the benchmarks;
- the run directory's file names spelled in one module (store.py);
- layers (the table of docs/architecture.md): a module imports only modules of its own
  layer or above, never one below (imports inside functions count too).
Prints each rule with what breaks it; exit 1 if any does.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "practicecli"
ARCHITECTURE = PKG.parent / "docs" / "architecture.md"
MAX_LINES = 450
# the engine runs only through the runner (which the executors call) and the benchmarks
ENGINE_USERS = {"runner.py", "bench.py", "bench_memory.py", "bench_update.py", "engine.py"}
# a run directory's file names as string literals (not methods such as read_manifest)
NAMES = re.compile(r"[\"'](_checkpoint|_manifest|_snapshots|_steps\.parquet|episodes\.parquet)")


def layers() -> dict[str, int]:
    """Module (dotted, under practicecli) -> its layer's row in the architecture table."""
    out: dict[str, int] = {}
    rows = [ln for ln in ARCHITECTURE.read_text().splitlines() if ln.startswith("| ")][2:]
    for i, row in enumerate(rows):
        cells = row.split("|")
        for name in re.findall(r"`([\w/]+)(?:\.py|/)`", cells[2]):
            out[name.replace("/", ".")] = i
    return out


def imports(path: Path) -> set[str]:
    """The practicecli modules ``path`` imports (anywhere in it), dotted, without the prefix."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if (
            isinstance(node, ast.ImportFrom)
            and node.module
            and node.module.startswith("practicecli")
        ):
            mod = node.module.removeprefix("practicecli").lstrip(".")
            if mod:
                found.add(mod)
            else:  # from practicecli import a, b
                found |= {a.name for a in node.names}
        elif isinstance(node, ast.Import):
            found |= {a.name.removeprefix("practicecli.") for a in node.names
                      if a.name.startswith("practicecli.")}  # fmt: skip
    return found


def layer_of(module: str, table: dict[str, int]) -> int | None:
    parts = module.split(".")
    for k in range(len(parts), 0, -1):  # envs.maze -> envs
        if ".".join(parts[:k]) in table:
            return table[".".join(parts[:k])]
    return None


def upward(files: list[Path]) -> list[str]:
    table = layers()
    bad = []
    for f in files:
        mod = ".".join(f.relative_to(PKG).with_suffix("").parts).removesuffix(".__init__")
        mine = layer_of(mod, table)
        if mine is None:
            continue
        for other in sorted(imports(f)):
            theirs = layer_of(other, table)
            if theirs is not None and theirs > mine:
                bad.append(f"{mod} -> {other}")
    return bad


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
        "engine imported outside the runner and benchmarks: "
        + (", ".join(str(f.relative_to(PKG)) for f in engine) or "none")
    )
    print(f"run-directory file names spelled in: {', '.join(spelled)}")
    unlisted = sorted(
        str(f.relative_to(PKG))
        for f in files
        if f.name != "__init__.py" and f.name != "__main__.py"
        and layer_of(".".join(f.relative_to(PKG).with_suffix("").parts), layers()) is None
    )  # fmt: skip
    print("modules missing from docs/architecture.md's table: " + (", ".join(unlisted) or "none"))
    bad = upward(files)
    print("imports of a layer below: " + (", ".join(bad) or "none"))
    ok = not long and not engine and spelled == ["store.py"] and not unlisted and not bad
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
