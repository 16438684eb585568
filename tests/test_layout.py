"""benchmarks/layout_check.py: the folders are the layers, imports go only downward, no
cycles, every module documented. Checked on the package as it is and on copies with
one rule broken on purpose."""

from __future__ import annotations

import importlib.util
import shutil
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def layout():
    spec = importlib.util.spec_from_file_location(
        "layout_check", REPO / "benchmarks" / "layout_check.py"
    )
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules["layout_check"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture
def copy(tmp_path):
    pkg = tmp_path / "practicecli"
    shutil.copytree(REPO / "practicecli", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    doc = tmp_path / "architecture.md"
    shutil.copy(REPO / "docs" / "architecture.md", doc)
    return pkg, doc


def _line(lines: list[str], start: str) -> str:
    (line,) = [ln for ln in lines if ln.startswith(start)]
    return line


def _plant(path: Path, text: str) -> None:
    path.write_text(path.read_text() + "\n" + text + "\n")


def test_the_package_keeps_its_layers(layout):
    ok, lines = layout.check(REPO / "practicecli", REPO / "docs" / "architecture.md")
    assert _line(lines, "import cycles") == "import cycles: 0"
    assert _line(lines, "imports of a layer above") == "imports of a layer above: 0"
    assert (
        _line(lines, "modules missing from docs")
        == "modules missing from docs/architecture.md: none"
    )
    assert _line(lines, "modules in no layer") == "modules in no layer of the table: none"
    assert ok, "\n".join(lines)


def test_the_layers_are_the_tables_rows_bottom_first(layout):
    table = layout.layers(REPO / "docs" / "architecture.md")
    order = [row[0] for row in table]
    assert order == ["errors.py", "specs/", "envs/", "results/", "agent/", "run/", "thesis/",
                     "look/", "bench/", "cli/"]  # fmt: skip
    assert layout.layer_of("run.engine", table) == 5
    assert layout.layer_of("errors", table) == 0


def test_a_planted_cycle_inside_a_layer_fails_and_is_named(layout, copy):
    pkg, doc = copy
    # specs/config.py is imported by specs/profiles.py; importing back closes a cycle
    _plant(
        pkg / "specs" / "config.py",
        "def _late():\n    from practicecli.specs import profiles  # noqa\n",
    )
    ok, lines = layout.check(pkg, doc)
    assert not ok
    cyc = _line(lines, "import cycles")
    assert cyc.startswith("import cycles: 1; ")
    assert "specs.config" in cyc and "specs.profiles" in cyc
    assert _line(lines, "imports of a layer above") == "imports of a layer above: 0"


def test_a_planted_upward_import_fails_and_is_named(layout, copy):
    pkg, doc = copy
    _plant(pkg / "results" / "files.py", "from practicecli.look import plots  # noqa")
    ok, lines = layout.check(pkg, doc)
    assert not ok
    assert _line(lines, "imports of a layer above") == (
        "imports of a layer above: 1: results.files -> look.plots"
    )
    assert _line(lines, "import cycles") == "import cycles: 0"  # plots imports nothing back


def test_a_module_the_page_does_not_name_fails(layout, copy):
    pkg, doc = copy
    (pkg / "thesis" / "extra.py").write_text('"""An undocumented module."""\n')
    ok, lines = layout.check(pkg, doc)
    assert not ok
    assert _line(lines, "modules missing from docs") == (
        "modules missing from docs/architecture.md: thesis/extra.py"
    )


def test_a_subpackage_that_does_not_say_what_it_may_import_fails(layout, copy):
    pkg, doc = copy
    (pkg / "look" / "__init__.py").write_text('"""Pictures."""\n')
    ok, lines = layout.check(pkg, doc)
    assert not ok
    assert _line(lines, "subpackages whose docstring").endswith(": look/__init__.py")


def test_the_script_exits_1_on_a_broken_rule(layout, copy, capsys):
    pkg, doc = copy
    _plant(pkg / "agent" / "losses.py", "from practicecli.run import engine  # noqa")
    assert layout.main(["--package", str(pkg), "--architecture", str(doc)]) == 1
    out = capsys.readouterr().out
    assert "agent.losses -> run.engine" in out
    assert "engine imported outside the runner and benchmarks: agent/losses.py" in out


def test_modules_without_a_test_module_of_their_own_are_named(layout, tmp_path):
    pkg, tests = tmp_path / "pkg", tmp_path / "tests"
    for f in ("specs/profiles.py", "specs/paper.py", "run/runner.py", "errors.py"):
        (pkg / f).parent.mkdir(parents=True, exist_ok=True)
        (pkg / f).write_text("")
    tests.mkdir()
    for t in ("test_profiles.py", "test_run.py"):  # one per module, one per folder
        (tests / t).write_text("")
    assert layout.untested_modules(pkg, tests) == ["errors.py", "specs/paper.py"]
