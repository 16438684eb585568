"""The layout rules of the package (issues 18 and 41), checked: anyone can run it.

    python benchmarks/layout_check.py [--package DIR] [--architecture FILE]

- the folders are the layers: docs/architecture.md's table lists them bottom to top
  (``errors.py``, ``specs/``, ``envs/``, ``results/``, ``agent/``, ``run/``, ``thesis/``,
  ``look/``, ``bench/``, ``cli/``); a module imports only modules of its own layer or
  below, never one above (imports inside functions count too);
- no import cycles between modules, inside a layer or across (each cycle is named);
- every module is named in docs/architecture.md, by its path under the package;
- every subpackage's ``__init__`` docstring says what it may import ("May import:");
- no module over 450 lines;
- ``run/engine.py`` imported only by the runner (which the executors call) and the
  benchmarks;
- a run directory's file names spelled in one module (``results/store.py``);
- the tests mirror the package: every module has ``tests/test_<module>.py`` or
  ``tests/test_<folder>.py``.

Prints each rule with what breaks it; exit 1 if any does.
"""

from __future__ import annotations

import argparse
import ast
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MAX_LINES = 450
# the engine runs only through the runner (which the executors call) and the benchmarks
ENGINE_USERS = {"run/runner.py", "run/engine.py", "bench/speed.py", "bench/calibrate.py",
                "bench/memory.py", "bench/update.py"}  # fmt: skip
STORE = "results/store.py"
# a run directory's file names as string literals (not methods such as read_manifest)
NAMES = re.compile(r"[\"'](_checkpoint|_manifest|_snapshots|_steps\.parquet|episodes\.parquet)")


def layers(architecture: Path) -> list[list[str]]:
    """The table's rows, bottom first: each row's modules and folders as written
    (``errors.py``, ``specs/``)."""
    rows: list[str] = []
    for ln in architecture.read_text().splitlines():  # the page's first table only
        if ln.startswith("| "):
            rows.append(ln)
        elif rows:
            break
    rows = rows[2:]
    return [re.findall(r"`([\w/]+(?:\.py|/))`", row.split("|")[2]) for row in rows]


def module_name(pkg: Path, path: Path) -> str:
    name = ".".join(path.relative_to(pkg).with_suffix("").parts)
    return "" if name == "__init__" else name.removesuffix(".__init__")


def imports(path: Path, modules: set[str]) -> set[str]:
    """The package's modules that ``path`` imports (anywhere in it), dotted, without the
    package's name: ``from practicecli.run import engine`` gives ``run.engine``."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module != "practicecli" and not node.module.startswith("practicecli."):
                continue
            mod = node.module.removeprefix("practicecli").lstrip(".")
            for a in node.names:  # `from practicecli.run import engine`: a module
                sub = f"{mod}.{a.name}" if mod else a.name
                if sub in modules:
                    found.add(sub)
                elif mod:
                    found.add(mod)
        elif isinstance(node, ast.Import):
            found |= {a.name.removeprefix("practicecli.") for a in node.names
                      if a.name.startswith("practicecli.")}  # fmt: skip
    return found - {""}


def layer_of(module: str, table: list[list[str]]) -> int | None:
    """The row of the module's folder (or of the module itself, for top-level ones)."""
    top = module.split(".")[0]
    for i, row in enumerate(table):
        if f"{top}/" in row or f"{top}.py" in row:
            return i
    return None


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected set of two or more modules (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def check(pkg: Path, architecture: Path) -> tuple[bool, list[str]]:
    files = sorted(pkg.rglob("*.py"))
    modules = {module_name(pkg, f) for f in files}
    table = layers(architecture)
    graph = {module_name(pkg, f): imports(f, modules) for f in files}
    # a package's __init__ importing its own modules (envs/__init__) is not a cycle
    for m in graph:
        graph[m] = {o for o in graph[m] if not (o.startswith(m + ".") and m in modules)}
    doc = architecture.read_text()
    # folders of package data (an empty __init__ beside data files: data/, envs/maps/)
    data = {module_name(pkg, f) for f in files
            if f.name == "__init__.py" and f.parent != pkg
            and not any(g.suffix == ".py" and g != f for g in f.parent.iterdir())}  # fmt: skip
    rel = {f: f.relative_to(pkg).as_posix() for f in files}
    lines = []

    long = [f"{rel[f]} ({n})" for f in files if (n := len(f.read_text().splitlines())) > MAX_LINES]
    lines.append(f"modules over {MAX_LINES} lines: " + (", ".join(long) or "none"))
    engine = [
        rel[f] for f in files
        if rel[f] not in ENGINE_USERS and "run.engine" in graph[module_name(pkg, f)]
    ]  # fmt: skip
    lines.append(
        "engine imported outside the runner and benchmarks: " + (", ".join(engine) or "none")
    )
    spelled = sorted({rel[f] for f in files if NAMES.search(f.read_text())})
    lines.append(f"run-directory file names spelled in: {', '.join(spelled) or 'none'}")
    unlisted = sorted(
        rel[f] for f in files
        if f.name not in ("__init__.py", "__main__.py") and f"`{rel[f]}`" not in doc
    )  # fmt: skip
    lines.append("modules missing from docs/architecture.md: " + (", ".join(unlisted) or "none"))
    unlayered = sorted(
        m for m in modules if m and m != "__main__" and m not in data and layer_of(m, table) is None
    )
    lines.append("modules in no layer of the table: " + (", ".join(unlayered) or "none"))
    silent = sorted(
        rel[f] for f in files
        if f.name == "__init__.py" and f.parent != pkg and module_name(pkg, f) not in data
        and "May import:" not in (ast.get_docstring(
            ast.parse(f.read_text())) or "")
    )  # fmt: skip
    lines.append("subpackages whose docstring does not say what they may import: "
                 + (", ".join(silent) or "none"))  # fmt: skip
    upward = []
    for m, deps in sorted(graph.items()):
        mine = layer_of(m, table) if m else 0
        for o in sorted(deps):
            theirs = layer_of(o, table)
            if mine is not None and theirs is not None and theirs > mine:
                upward.append(f"{m} -> {o}")
    lines.append(
        f"imports of a layer above: {len(upward)}" + (": " + ", ".join(upward) if upward else "")
    )
    found = cycles(graph)
    lines.append(f"import cycles: {len(found)}"
                 + ("".join(f"; {' <-> '.join(c)}" for c in found)))  # fmt: skip
    ok = not (long or engine or unlisted or unlayered or silent or upward or found)
    ok = ok and spelled == [STORE]
    tests = pkg.parent / "tests"
    if tests.is_dir():  # the tests mirror the package
        untested = untested_modules(pkg, tests)
        lines.append(
            f"modules with no test module named after them or their folder: {len(untested)}"
            + (": " + ", ".join(untested) if untested else "")
        )
        ok = ok and not untested
    return ok, lines


def untested_modules(pkg: Path, tests: Path) -> list[str]:
    """Modules with neither ``tests/test_<module>.py`` nor ``tests/test_<folder>.py``."""
    have = {f.stem.removeprefix("test_") for f in tests.glob("test_*.py")}
    return sorted(
        f.relative_to(pkg).as_posix() for f in pkg.rglob("*.py")
        if f.name not in ("__init__.py", "__main__.py") and f.parent.name != "data"
        and f.stem not in have and f.parent.name not in have
    )  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--package", type=Path, default=REPO / "practicecli")
    ap.add_argument("--architecture", type=Path, default=REPO / "docs" / "architecture.md")
    args = ap.parse_args(argv)
    ok, lines = check(args.package.resolve(), args.architecture)
    print("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
