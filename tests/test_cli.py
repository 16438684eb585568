"""The real CLI through Typer's CliRunner: smoke runs, plots, compare, and bad input."""

from __future__ import annotations

import dataclasses
import json
import typing

import pandas as pd
import pytest
from typer.testing import CliRunner

from practicecli.cli import app
from practicecli.cli.common import parse_seeds
from practicecli.specs.config import RunSpec

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def smoke_results(tmp_path_factory, copy_smoke_runs):
    """fig5.5 at the smoke profile, seeds 0 and 1: the session's runs, copied."""
    root = tmp_path_factory.mktemp("cli")
    copy_smoke_runs(root / "R", ("base", "one-step"), (0, 1))
    return root


def test_run_writes_rows_for_both_methods_and_seeds(tmp_path):
    r = invoke("run", "fig5.5", "--seeds", 2, "--profile", "smoke", "--device", "cpu",
               "--results-dir", tmp_path, "--set", "schedule.rl_budget=2")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert r.output.count("│ done") == 4  # the summary table: every run finished
    df = pd.read_parquet(tmp_path / "runs")
    assert sorted(df.groupby(["method", "seed"]).size().index.tolist()) == [
        ("base", 0),
        ("base", 1),
        ("one-step", 0),
        ("one-step", 1),
    ]
    assert (df.groupby(["method", "seed"])["episode"].max() == 1).all()  # 2 episodes each


def test_rerun_skips_finished_runs(smoke_results):
    r = invoke(
        "run",
        "fig5.5",
        "--seeds",
        2,
        "--profile",
        "smoke",
        "--results-dir",
        smoke_results / "R",
        "--device",
        "cpu",
    )
    assert r.exit_code == 0
    assert r.output.count("│ skipped") == 4  # the summary table: every run skipped


def test_plot_writes_png_and_pdf(smoke_results):
    figs = smoke_results / "F"
    r = invoke(
        "plot",
        "fig5.5",
        "fig5.1",
        "table5.1",
        "--results-dir",
        smoke_results / "R",
        "--figures-dir",
        figs,
    )
    assert r.exit_code == 0, r.output
    for name in ("fig5.5.png", "fig5.5.pdf", "fig5.1.png", "table5.1.md", "table5.1.png"):
        assert (figs / name).stat().st_size > 1000 or name.endswith(".md")
    assert "profile smoke" in (figs / "table5.1.md").read_text()


def test_plot_missing_runs_says_which_and_how(smoke_results):
    r = invoke(
        "plot",
        "fig5.10",
        "--results-dir",
        smoke_results / "R",
        "--figures-dir",
        smoke_results / "F2",
    )
    assert r.exit_code == 1
    assert "maze16/base" in r.output and "practice run fig5.10" in r.output


def test_compare_json(smoke_results):
    r = invoke(
        "compare", "base", "one-step", "--results-dir", smoke_results / "R", "--format", "json"
    )
    assert r.exit_code == 0, r.output
    rows = json.loads(r.output)
    assert [row["method"] for row in rows] == ["base", "one-step"]
    assert rows[0]["seeds"] == 2
    # final = mean return of the last 10% of the budget (6 episodes: the last one); P(one-step
    # > base) + half the ties, over the 2 x 2 pairs of seeds, by hand from the rows
    df = pd.read_parquet(smoke_results / "R" / "runs")
    last = df[df["kind"] == "train"].sort_values("episode").groupby(["method", "seed"]).last()
    b, o = last.loc["base", "return"].tolist(), last.loc["one-step", "return"].tolist()
    want = sum((x > y) + 0.5 * (x == y) for x in o for y in b) / 4
    assert rows[1]["p_improvement_vs_first"] == pytest.approx(want)
    assert rows[1]["env_interactions"] == rows[1]["env_steps"] + 200


def test_compare_table_prints_brackets_as_text(smoke_results, monkeypatch):
    # 6 smoke episodes never fill a 10-episode window: no seed reaches the threshold, and
    # the cell's "[not reached, not reached]" is text, not a rich style tag to swallow.
    from practicecli.cli import common

    monkeypatch.setattr(common.out, "_width", 250)  # one line per row (COLUMNS is read once)
    r = invoke("compare", "base", "one-step", "--results-dir", smoke_results / "R")
    assert r.exit_code == 0, r.output
    rows = [line for line in r.output.splitlines() if line.startswith("│")]
    assert len(rows) == 2
    for line in rows:
        assert "│ not reached [not reached, not reached] (0% reached) │" in line
    assert "episodes to 0 (median [95% CI])" in r.output
    twice = invoke(
        "compare", "base", "base", "--results-dir", smoke_results / "R", "--format", "json"
    )
    assert [row["method"] for row in json.loads(twice.output)] == ["base"]  # named twice, one row


def test_aggregate_and_report(smoke_results):
    r = invoke("aggregate", "fig5.5", "--results-dir", smoke_results / "R")
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(smoke_results / "R" / "aggregate" / "fig5.5.parquet")
    assert {"env", "method", "x", "x_unit", "mean", "ci_low", "ci_high", "n_seeds"} <= set(df)
    assert (df["n_seeds"] == 2).all()
    r = invoke("report", "--results-dir", smoke_results / "R")
    assert r.exit_code == 0, r.output
    assert r.output.count("Verdict") == 7
    assert "shrunk profile `smoke`" in r.output


def spec_keys(cls: type, prefix: str = "") -> list[str]:
    """Every leaf field of a spec dataclass as a dotted key, from the class alone."""
    hints = typing.get_type_hints(cls)
    out: list[str] = []
    for f in dataclasses.fields(cls):
        t = hints[f.name]
        if dataclasses.is_dataclass(t):
            out += spec_keys(t, f"{prefix}{f.name}.")
        else:
            out.append(f"{prefix}{f.name}")
    return out


def test_show_prints_keys_that_set_accepts():
    r = invoke("show", "fig5.5", "--profile", "quick")
    assert r.exit_code == 0
    first = r.output.split("\n\n")[0].splitlines()  # the base spec's block
    pairs = dict(ln.split(" = ", 1) for ln in first[1:])
    assert list(pairs) == spec_keys(RunSpec)  # every field of the spec, in its order
    assert pairs["dqn.lr"] == "0.001" and pairs["schedule.rl_budget"] == "100"
    # every printed value is accepted back by --set and leaves both specs' hashes alone;
    # the target fixes env.id and method, --reading the reading
    fixed = {"env.id", "method", "reading"}
    sets = [a for k, v in pairs.items() if k not in fixed for a in ("--set", f"{k}={v}")]
    r2 = invoke("show", "fig5.5", "--profile", "quick", *sets)
    assert r2.exit_code == 0, r2.output
    heads = [ln for ln in r.output.splitlines() if ln.startswith("# ")]
    assert len(heads) == 2 and [ln for ln in r2.output.splitlines() if ln.startswith("# ")] == heads


def test_set_changes_the_config_hash():
    a = invoke("show", "fig5.5", "--profile", "smoke").output.splitlines()[0]
    b = invoke("show", "fig5.5", "--profile", "smoke", "--set", "dqn.lr=0.002").output
    assert a != b.splitlines()[0] and "dqn.lr = 0.002" in b


def test_dry_run_prints_the_plan(tmp_path):
    r = invoke(
        "run", "fig5.10", "--seeds", 3, "--profile", "quick", "--dry-run", "--results-dir", tmp_path
    )
    assert r.exit_code == 0
    assert "18 runs" in r.output
    assert not (tmp_path / "runs").exists()


def test_seeds_as_a_count_a_range_or_a_list_in_their_order(tmp_path):
    assert parse_seeds("3") == [0, 1, 2]
    assert parse_seeds("5-9") == [5, 6, 7, 8, 9]
    assert parse_seeds("7-7") == [7]
    assert parse_seeds("4,3,0") == [4, 3, 0]
    r = invoke(
        "run", "fig5.5", "--method", "base", "--seeds", "4,1", "--profile", "quick",
        "--dry-run", "--results-dir", tmp_path,
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    seeds = [ln.split("│")[3].strip() for ln in r.output.splitlines() if "maze8/base" in ln]
    assert seeds == ["4", "1"]  # in the order given: a second machine takes them from the top


def test_list_names_every_figure():
    r = invoke("list")
    assert r.exit_code == 0
    for fid in ("fig5.1", "fig5.5", "fig5.10", "fig5.13", "fig6.2", "table5.2"):
        assert fid in r.output


def test_activation_figure_from_the_snapshots(smoke_results, tmp_path):
    r = invoke("plot", "fig6.1", "--results-dir", smoke_results / "R", "--figures-dir", tmp_path)
    assert r.exit_code == 0, r.output
    assert (tmp_path / "fig6.1.png").stat().st_size > 5_000
    md = (tmp_path / "fig6.1.md").read_text()
    cka = [float(line.split("|")[2]) for line in md.splitlines() if line.startswith("| conv")]
    assert len(cka) == 3 and all(0.0 <= v <= 1.0 + 1e-9 for v in cka)
    assert "Framed red (seed 0): filter " in md
    assert "| dead in both | dead in one only (scored 0) |" in md
    similar, dead = md.split("Dead filters (all zeros over the ")
    seeds = [line for line in similar.splitlines() if line.startswith(("| 0 |", "| 1 |"))]
    assert len(seeds) == 2  # both one-step seeds pooled, one row each
    # each seed's dead conv-3 / conv-2 filters at the five stages, base's from its own runs
    assert (
        "| seed | practice network, untrained | after practice | Q network after RL | "
        "base DQN at initialisation | base DQN after RL |" in dead
    )
    rows = [line for line in dead.splitlines() if line.startswith(("| 0 |", "| 1 |"))]
    assert len(rows) == 2 and all(len(r.split("|")) == 8 and " / " in r for r in rows)
    assert "For one-step the dense layer (fc) is never transferred" in md


def _main(*args: str, **kw):
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "practicecli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)


def test_the_bare_command_prints_help_and_the_version_is_there():
    from practicecli import __version__

    r = _main()
    assert r.returncode == 0 and "Usage: practice" in r.stdout and "error" not in r.stderr
    v = _main("--version")
    assert v.returncode == 0 and v.stdout.startswith(f"practicecli {__version__} (commit ")
    assert "torch " in v.stdout and "CUDA " in v.stdout
    bad = _main("run")
    assert bad.returncode == 2
    assert bad.stderr.strip() == "error: Missing argument 'TARGET'. (see `practice run --help`)"
    sub = _main("bench", "update", "--nope")
    assert sub.returncode == 2 and "(see `practice bench update --help`)" in sub.stderr


def test_help_screens_show_placeholders_not_python_types():
    r = _main("compare", "--help")
    assert r.returncode == 0
    for raw in ("<bool>", "<str>", "<list[str]>", "<path>", "{methods}"):
        assert raw not in r.stdout
    assert "--profile PROFILE" in r.stdout or "--profile TEXT" in r.stdout
    assert "Use runs of this profile" in r.stdout


def test_a_closed_pipe_is_not_a_failure():
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-m", "practicecli", "show", "fig5.10"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stdout.readline().startswith(b"# fig5.10")
    proc.stdout.close()  # like `| head -1`
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err


@pytest.mark.slow
def test_without_a_terminal_progress_is_plain_lines_and_the_plan_comes_first(tmp_path):
    r = _main("run", "fig5.5", "--method", "base", "--profile", "smoke", "--device", "cpu",
              "--results-dir", str(tmp_path / "R"))  # fmt: skip
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert lines[0].startswith("1 run at profile smoke: 1 to do (0 from a checkpoint), 0 done;")
    assert "maze8/base seed 0 [1/1] train 6 episodes: 0/6 episodes" in r.stderr
    assert "1/1 runs: maze8/base seed 0 done" in r.stderr


def test_dry_run_estimates_what_is_left_of_a_run_that_resumes(tmp_path, round_rates):
    from practicecli.results import store
    from practicecli.specs.profiles import resolve

    # one-step maze8 paper at round_rates: 100 + 5,000 + 0 + 6,000 s
    spec = resolve("maze8", "one-step", "paper")
    run = store.Store(tmp_path / "R").run_dir(spec, 1)
    run.path.mkdir(parents=True)
    manifest = {
        "run_id": run.name, "env": "maze8", "method": "one-step", "seed": 1,
        "config_hash": spec.config_hash, "status": "interrupted", "error": "SIGINT",
        "counters": {"phase": 3, "phase_progress": 225},
    }  # fmt: skip
    run.manifest_path.write_text(json.dumps(manifest))
    args = ("run", "fig5.5", "--method", "one-step", "--seeds", 2, "--profile", "paper")
    r = invoke(*args, "--dry-run", "--results-dir", tmp_path / "R")
    assert r.exit_code == 0, r.output
    rows = {ln.split("│")[3].strip(): ln for ln in r.output.splitlines() if spec.config_hash in ln}
    assert "new" in rows["0"] and "3.1 h" in rows["0"]  # 11,100 s
    # 75 of 300 episodes of 20 steps left: 1,500 s
    assert "resume (phase 4/4," in rows["1"] and "25 min" in rows["1"]
    assert "2 runs, estimated 3.5 h one after another" in " ".join(r.output.split())


def test_status_estimates_what_is_left_of_each_unfinished_run(tmp_path, round_rates):
    """`practice status` says how long each unfinished run has left from where it was
    saved, at the rates `practice run` would use: one-step maze8 paper, interrupted 225
    episodes into its 300 of 20 steps at 1 s a step: 75 x 20 x 1 = 1,500 s; a done run
    and a failed one have nothing left to estimate."""
    from practicecli.results import store
    from practicecli.results.rows import Counters
    from practicecli.specs.profiles import resolve

    spec = resolve("maze8", "one-step", "paper")
    results = store.Store(tmp_path / "R")
    for seed, status, counters in ((1, "interrupted", {"phase": 3, "phase_progress": 225}),
                                   (2, "failed", {"phase": 3, "phase_progress": 10}),
                                   (3, "done", {"phase": 4, "phase_progress": 0})):  # fmt: skip
        run = results.run_dir(spec, seed)
        run.path.mkdir(parents=True)
        m = store.Manifest(run_id=run.name, env="maze8", method="one-step", seed=seed,
                           config_hash=spec.config_hash, status=status, spec=spec,
                           counters=Counters(**counters))  # fmt: skip
        run.manifest_path.write_text(json.dumps(m.to_json()))
    r = invoke("status", "--format", "json", "--results-dir", tmp_path / "R")
    assert r.exit_code == 0, r.output
    left = {row["seed"]: row.get("left_s") for row in json.loads(r.output)}
    assert left == {1: 1500, 2: None, 3: None}
    table = invoke("status", "--results-dir", tmp_path / "R").output
    line = next(ln for ln in table.splitlines() if results.run_dir(spec, 1).name in ln)
    assert "│ 25 min " in line
    assert "left (est.)" in " ".join(table.split())


def test_status_shows_a_corrupt_manifest_as_a_row_and_estimates_the_rest(tmp_path, monkeypatch):
    """A corrupt manifest is one row ("corrupt"), not a failed `practice status`; it gives
    no rate, and the other runs are estimated as before (here, from the packaged rates:
    the only other run has no phase seconds)."""
    from practicecli.results import store
    from practicecli.results.rows import Counters
    from practicecli.run import costs
    from practicecli.specs.profiles import resolve

    monkeypatch.delenv(costs.RATES_ENV, raising=False)
    monkeypatch.setenv(costs.CACHE_ENV, str(tmp_path / "cache.json"))
    spec = resolve("maze8", "one-step", "paper")
    results = store.Store(tmp_path / "R")
    run = results.run_dir(spec, 1)
    run.path.mkdir(parents=True)
    m = store.Manifest(run_id=run.name, env="maze8", method="one-step", seed=1,
                       config_hash=spec.config_hash, status="interrupted", spec=spec,
                       counters=Counters(phase=3, phase_progress=225))  # fmt: skip
    run.manifest_path.write_text(json.dumps(m.to_json()))
    bad = results.runs / "zz-corrupt"
    bad.mkdir()
    (bad / "_manifest.json").write_text("{not json")
    r = invoke("status", "--format", "json", "--results-dir", tmp_path / "R")
    assert r.exit_code == 0, r.output
    rows = {row["run"]: row for row in json.loads(r.output)}
    assert rows["zz-corrupt"]["state"] == "corrupt"
    assert "corrupt manifest (not valid JSON)" in rows["zz-corrupt"]["detail"]
    # the packaged rates: 75 of 300 episodes left at their maze8 step and episode figures
    table = costs.rates()
    step = table["seconds_per_env_step"]["maze8"]["value"]
    episode = costs.steps_per_episode("maze8", 500, table, spec.reading)
    assert rows[run.name]["left_s"] == round(75 * episode * step)


def test_tables_off_a_terminal_print_at_their_natural_width():
    """`practice compare ... | cat`: no header squeezed into "episo…" (issue 40, item 6)."""
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).parents[1]
    proc = subprocess.run(
        [sys.executable, "-m", "practicecli", "compare", "base", "one-step", "--env", "maze8",
         "--profile", "paper", "--results-dir", str(repo / "evidence" / "paper")],
        capture_output=True, text=True, timeout=300, cwd=repo,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    header = next(ln for ln in proc.stdout.splitlines() if "method" in ln)
    assert "episodes to 0 (median [95% CI])" in header and "…" not in proc.stdout


def test_show_sources_names_the_step_that_set_each_value():
    plain = invoke("show", "arm.locked", "--profile", "quick", "--set", "dqn.lr=0.002")
    r = invoke("show", "arm.locked", "--profile", "quick", "--set", "dqn.lr=0.002", "--sources")
    assert r.exit_code == 0, r.output
    blocks = r.output.split("\n\n")
    locked = next(b for b in blocks if b.startswith("# arm.locked maze8/one-step-locked "))
    rows = {}
    for line in locked.splitlines():
        if " = " in line and not line.startswith("#"):
            pair, _, where = line.partition("  # ")
            rows[pair.split(" = ")[0].strip()] = (pair.strip(), where)
    # the same key = value lines as without --sources, in the same order
    same = next(b for b in plain.output.split("\n\n") if b.startswith(locked.splitlines()[0]))
    assert [p for p, _ in rows.values()] == same.splitlines()[1:]
    where = {k: w for k, (_, w) in rows.items()}
    assert where["dqn.gamma"] == "paper"  # Table 5.1's 0.9
    assert where["env.max_episode_steps"] == "profile quick"  # 500 moves shrunk to 150
    assert where["dqn.epsilon.clock"] == "reading eps-per-step"  # the default reading
    assert where["dqn.lr"] == "--set"
    assert where["schedule.lock_after_transfer"] == "variant one-step-locked"


@pytest.mark.parametrize("args", [["--help"], ["list"], ["status", "--results-dir", "R"]])
def test_commands_that_train_nothing_start_without_importing_torch(args, tmp_path):
    """torch's import is most of a second's startup on its own: `practice --help`,
    `list` and `status` answer without it (only running, benchmarking and loading
    snapshots need it)."""
    import subprocess
    import sys

    probe = (
        "import sys\nfrom practicecli.cli import main\n"
        f"sys.argv = ['practice', *{args!r}]\n"
        "try:\n    main()\nexcept SystemExit as e:\n    code = e.code\nelse:\n    code = 0\n"
        "print('exit', code, 'torch', 'torch' in sys.modules)\n"
    )
    r = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    assert r.stdout.strip().splitlines()[-1] == "exit 0 torch False", r.stdout + r.stderr
