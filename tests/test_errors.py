"""Bad input, through the real CLI: one line naming the bad value and the valid choices,
exit 2 (usage) or 1 (runtime), no traceback, and nothing already written changed.

Every case runs against a store that already holds a finished run (and a figures
directory with a figure in it); the test fingerprints every file before and after.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest
import torch

SMOKE = ["--profile", "smoke", "--device", "cpu"]


@pytest.fixture(scope="module")
def written(tmp_path_factory, copy_smoke_runs):
    """A store with a finished smoke run of maze8/base (the session's, copied), and a
    figure drawn."""
    from typer.testing import CliRunner

    from practicecli.cli import app

    root = tmp_path_factory.mktemp("written")
    runner = CliRunner()
    copy_smoke_runs(root / "R", ("base",))
    r = runner.invoke(app, ["plot", "table5.1", "--figures-dir", str(root / "F")])
    assert r.exit_code == 0, r.output
    return root


def fingerprint(root: Path) -> dict[str, tuple[int, str]]:
    return {
        str(p.relative_to(root)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def bad(cli, root: Path, *args, code: int) -> str:
    """Run a bad command; check the exit code, the one line, and that nothing changed."""
    before = fingerprint(root)
    r = cli(*args)
    assert r.exit_code == code, r.output
    assert "Traceback" not in r.output
    lines = [ln for ln in r.output.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, r.output
    assert lines[0].startswith("error: ")
    assert fingerprint(root) == before, "a bad command changed files already written"
    return lines[0]


MAPS = {  # the fault each message must name -> a map with it
    "no goal": "S...\n....\n....\n....\n",
    "ragged rows": "S...\n...\n....\n...G\n",
    "the goal is unreachable": "S.#.\n..#.\n###.\n...G\n",
    "unknown character 'x'": "S...\n.x..\n....\n...G\n",
}


USAGE = [
    (["run", "fig9.9"], ["unknown figure 'fig9.9'", "valid: fig5.1"]),
    (["run", "fig5.5", "--seeds", "0"], ["--seeds 0", "positive whole number"]),
    (["run", "fig5.5", "--seeds", "-2"], ["--seeds -2"]),
    (["run", "fig5.5", "--seeds", "abc"], ["--seeds abc", "a range A-B"]),
    (["run", "fig5.5", "--seeds", "9-5"], ["--seeds 9-5", "a list A,B,C"]),
    (["run", "fig5.5", "--seeds", "4,4"], ["--seeds 4,4", "each seed once"]),
    (["run", "fig5.5", "--profile", "fast"], ["--profile fast", "valid: paper, quick, smoke"]),
    (["run", "fig5.5", "--method", "greedy"], ["--method greedy", "valid: base, one-step"]),
    (["run", "fig5.5", "--env", "pong"], ["--env pong", "valid: maze8"]),
    (["run", "fig5.5", "--device", "tpu"], ["--device tpu", "valid: auto, cpu, cuda"]),
    (["run", "fig5.5", "--precision", "fp8"], ["--precision fp8", "valid: fp32, bf16"]),
    (["run", "fig5.5", "--set", "dqn.nope=1"], ["dqn.nope", "unknown key"]),
    (["run", "fig5.5", "--set", "dqn.batch_size=abc"], ["dqn.batch_size=abc", "integer"]),
    (["run", "fig5.5", "--set", "dqn.lr=-0.1"], ["dqn.lr=-0.1"]),
    (["run", "fig5.5", "--set", "dqn.batch_size=5000"], ["dqn.replay_capacity=1000"]),
    (["run", "fig5.5", "--set", "practice.target=pixels"], ["valid: stack, last_frame"]),
    (["run", "fig5.5", "--set", "practice.target=last_frame"], ["valid on the maze: stack"]),
    (["run", "fig5.7", "--set", "env.layout_seed=3"], ["for the maze, not Atari"]),
    (["run", "fig5.5", "--workers", "0"], ["--workers 0", "or auto"]),
    (["run", "fig5.5", "--executor", "dask"], ["--executor dask", "valid: local, ray"]),
    (["run", "fig5.5", "--executor", "ray", "--cpus-per-run", "0"], ["--cpus-per-run 0"]),
    (["run", "fig5.5", "--address", "10.0.0.1:6379"], ["only with --executor ray"]),
    (["compare", "base", "greedy"], ["unknown method 'greedy'", "valid:"]),
    (["compare", "base", "--format", "xml"], ["--format xml"]),
    (["plot", "fig9.9"], ["unknown figure 'fig9.9'"]),
    (["aggregate", "fig9.9"], ["unknown figure 'fig9.9'"]),
    (["aggregate", "fig5.5", "--profile", "fast"], ["--profile fast", "valid: paper, quick"]),
    # a typo gets the closest valid name (difflib)
    (["run", "fig5.55"], ["unknown figure 'fig5.55'; did you mean 'fig5.5'?"]),
    (["run", "fig5.5", "--set", "dqn.batch_sise=5"], ["did you mean 'dqn.batch_size'?"]),
    # `--method base one-step` makes one-step a target: say how to name two methods
    (
        ["run", "fig5.5", "--method", "base", "one-step"],
        ["'one-step' is a method, not a figure", "--method base --method one-step"],
    ),
    (["run", "fig5.5", "--method", "one-step-locked"], ["--method one-step-locked", "not among"]),
    (["export", "--to", "X", "--env", "mars"], ["--env mars: unknown", "valid: maze8"]),
]
if not torch.cuda.is_available():
    USAGE.append((["run", "fig5.5", "--device", "cuda"], ["--device cuda", "no CUDA GPU"]))


@pytest.mark.parametrize(("args", "needles"), USAGE, ids=[" ".join(a) for a, _ in USAGE])
def test_usage_errors_exit_2(args, needles, cli, written):
    line = bad(cli, written, *args, "--results-dir", written / "R", code=2)
    for needle in needles:
        assert needle in line


@pytest.mark.parametrize("fault", list(MAPS))
def test_a_malformed_maze_map_is_named_with_its_fault(fault, cli, written, tmp_path):
    path = tmp_path / "map.txt"
    path.write_text(MAPS[fault])
    args = ["run", "fig5.5", *SMOKE, "--results-dir", written / "R"]
    line = bad(cli, written, *args, "--set", f"env.map_file={path}", code=2)
    assert str(path) in line and fault in line


def test_a_results_dir_that_is_a_file(cli, written):
    f = written / "F" / "table5.1.md"
    line = bad(cli, written, "run", "fig5.5", *SMOKE, "--results-dir", f, code=2)
    assert str(f) in line and "is a file" in line
    for command in (["status"], ["plot", "fig5.5"], ["aggregate", "fig5.5"], ["compare", "base"],
                    ["report"]):  # fmt: skip
        line = bad(cli, written, *command, "--results-dir", f, code=2)
        assert line == f"error: --results-dir {f}: is a file, not a directory", command


def test_a_report_file_option_that_names_a_directory_or_sits_under_a_file(cli, written):
    d, f = written / "F", written / "F" / "table5.1.md"
    for flag in ("--output", "--html"):
        line = bad(cli, written, "report", "--results-dir", written / "R", flag, d, code=2)
        assert line == f"error: {flag} {d}: is a directory; give a file name"
        under = f / "report.md"
        line = bad(cli, written, "report", "--results-dir", written / "R", flag, under, code=2)
        assert line == f"error: {flag} {under}: cannot be created ({f} is a file)"


def test_a_figures_dir_that_is_a_file(cli, written):
    f = written / "F" / "table5.1.md"
    args = ["plot", "fig5.5", "--results-dir", written / "R", "--figures-dir", f]
    line = bad(cli, written, *args, code=2)
    assert line == f"error: --figures-dir {f}: is a file, not a directory"


def test_an_export_target_that_is_a_file_names_to(cli, written):
    f = written / "F" / "table5.1.md"
    args = ["export", "--results-dir", written / "R", "--to", f, "--snapshots", "none"]
    line = bad(cli, written, *args, code=2)
    assert line == f"error: --to {f}: is a file, not a directory"


def test_a_results_dir_that_cannot_be_created(cli, written):
    target = written / "F" / "table5.1.md" / "results"
    line = bad(cli, written, "run", "fig5.5", *SMOKE, "--results-dir", target, code=2)
    assert str(target) in line and "cannot be created" in line


@pytest.mark.parametrize(
    "args",
    [
        ["plot", "fig5.5"],
        ["aggregate", "fig5.5"],
        ["compare", "base", "one-step"],
        ["report"],
    ],
)
def test_commands_with_no_results_name_what_is_missing(args, cli, written, tmp_path):
    empty = tmp_path / "empty"
    extra = ["--figures-dir", empty / "F"] if args[0] == "plot" else []
    line = bad(cli, written, *args, "--results-dir", empty, *extra, code=1)
    assert "practice run" in line  # the command that makes them
    assert "no finished runs" in line or "no runs" in line
    assert not empty.exists()


def test_compare_shows_what_exists_and_marks_what_is_missing(cli, written):
    """The store has maze8/base at smoke (issue 40, item 1): compare shows base's row and
    marks iterative missing in its own row, with the one command that makes it (at the
    profile and reading asked for, through a figure that draws it: fig5.10)."""
    args = ["compare", "base", "iterative", "--env", "maze8", "--results-dir", written / "R"]
    before = fingerprint(written)
    r = cli(*args, "--profile", "smoke")
    assert r.exit_code == 0, r.output
    rows = {ln.split("│")[1].strip(): ln for ln in r.output.splitlines() if ln.count("│") > 3}
    assert rows.keys() == {"base", "iterative"}
    assert " 1     " in rows["base"] and "(1 seed: no CI)" in rows["base"]  # item 10
    assert "[" not in rows["base"].split("│")[7]  # final return: no "[-40.0, -40.0]"
    assert (
        "missing: make it with `practice run fig5.10 --env maze8 --method iterative "
        "--seeds 5 --profile smoke`" in rows["iterative"]
    )
    # json: the missing method is a row of its own with its command
    js = json.loads(cli(*args, "--profile", "smoke", "--format", "json").output)
    assert [(j["method"], j["seeds"], j.get("command")) for j in js] == [
        ("base", 1, None),
        ("iterative", 0, "practice run fig5.10 --env maze8 --method iterative --seeds 5 "
                         "--profile smoke"),
    ]  # fmt: skip
    # two readings: each reading's missing runs get that reading's command
    both = ["--profile", "smoke", "--reading", "eps-per-step", "--reading", "literal"]
    js = json.loads(cli(*args, *both, "--format", "json").output)
    assert [(j["method"], j["reading"], j.get("command")) for j in js] == [
        ("base", "eps-per-step", None),
        ("iterative", "eps-per-step", "practice run fig5.10 --env maze8 --method iterative "
                                      "--seeds 5 --profile smoke"),
        ("base", "literal", "practice run fig5.5 --env maze8 --method base --seeds 5 "
                            "--profile smoke --reading literal"),
        ("iterative", "literal", "practice run fig5.10 --env maze8 --method iterative "
                                 "--seeds 5 --profile smoke --reading literal"),
    ]  # fmt: skip
    assert fingerprint(written) == before


def test_compare_with_nothing_names_the_runs_and_one_command(cli, written):
    """No named method has runs: one line, the command at the profile asked for, only
    for runs some figure makes (no pong/iterative), for one environment."""
    line = bad(cli, written, "compare", "base", "iterative", "--env", "maze8", "--results-dir",
               written / "R", "--profile", "smoke", "--reading", "literal", code=1)  # fmt: skip
    assert "no finished runs of base, iterative on maze8" in line
    assert line.endswith(
        "make them with `practice run fig5.10 --env maze8 --method base --method iterative "
        "--seeds 5 --profile smoke --reading literal`"
    )
    shared = ["compare", "base", "shared", "--env", "breakout", "--results-dir", written / "R"]
    line = bad(cli, written, *shared, code=1)  # no --profile: the default, paper
    assert line.endswith(
        "`practice run fig5.13 --env breakout --method base --method shared --seeds 5 "
        "--profile paper`"
    )
    line = bad(cli, written, "compare", "iterative", "--results-dir", written / "R",
               "--profile", "smoke", code=1)  # fmt: skip
    assert line.count("practice run") == 1 and "pong" not in line


@pytest.fixture
def corrupt_copy(written, tmp_path):
    copy = tmp_path / "R"
    shutil.copytree(written / "R", copy)
    (path,) = copy.glob("runs/*/episodes.parquet")
    path.write_bytes(b"PAR1 this is not a parquet file")
    return copy, path


@pytest.mark.parametrize(
    "args",
    [
        ["compare", "base", "--env", "maze8", "--profile", "smoke"],
        ["plot", "fig5.5", "--profile", "smoke"],
        ["aggregate", "fig5.5", "--profile", "smoke"],
    ],
)
def test_a_corrupt_parquet_file_is_named(args, cli, corrupt_copy, tmp_path):
    copy, path = corrupt_copy
    extra = ["--figures-dir", tmp_path / "F"] if args[0] == "plot" else []
    line = bad(cli, tmp_path, *args, "--results-dir", copy, *extra, code=1)
    assert str(path) in line and "corrupt parquet file" in line


@pytest.mark.parametrize(
    "args",
    [
        ["run", "fig5.5", *SMOKE],
        ["plot", "fig5.5"],
        ["compare", "base"],
        ["aggregate", "fig5.5"],
        ["report"],
        ["status"],
    ],
)
def test_a_store_from_a_newer_schema_is_refused(args, cli, written, tmp_path):
    copy = tmp_path / "R"
    shutil.copytree(written / "R", copy)
    meta = copy / "store.json"
    meta.write_text(json.dumps({"schema_version": 99, "tool": "practicecli"}))
    extra = ["--figures-dir", tmp_path / "F"] if args[0] == "plot" else []
    line = bad(cli, tmp_path, *args, "--results-dir", copy, *extra, code=1)
    assert "newer practicecli" in line and "store schema 99" in line


def test_version_names_torch_cuda_and_the_commit(cli):
    import torch

    r = cli("--version")
    assert r.exit_code == 0
    assert r.output.startswith("practicecli 0.1.0 (commit ")
    assert f"torch {torch.__version__}" in r.output and "CUDA " in r.output


@pytest.mark.parametrize("args", [["compare", "base", "one-step"], ["plot", "fig5.5"], ["report"]])
def test_an_empty_store_points_at_the_banked_evidence(args, cli, copy_smoke_runs, tmp_path,
                                                      monkeypatch):  # fmt: skip
    """A fresh clone (issue 40, items 1 and 8): results/ is empty and evidence/ holds
    matching runs; the one error line says where they are."""
    copy_smoke_runs(tmp_path / "evidence" / "study", ("base", "one-step"))
    monkeypatch.chdir(tmp_path)
    extra = ["--figures-dir", tmp_path / "F"] if args[0] == "plot" else []
    line = bad(cli, tmp_path, *args, "--results-dir", "results", *extra, code=1)
    assert (
        "results holds no runs, but the banked evidence does: add --results-dir "
        f"{Path('evidence') / 'study'} (maze8 at smoke)" in line
    )
    # with no evidence/ beside it, no such hint
    monkeypatch.chdir(tmp_path / "evidence")
    assert "banked evidence" not in bad(cli, tmp_path, *args, "--results-dir", "results",
                                        *extra, code=1)  # fmt: skip
