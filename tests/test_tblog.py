"""TensorBoard: scalars written live by `practice run --tensorboard` and by `practice export
tensorboard` from the store, read back with TensorBoard's own event reader and checked
against the store's rows."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from practicecli.results import stats, store


def run_name(manifest):
    """--set makes the reading `custom`, so the name carries the content hash."""
    return f"maze8-one-step-custom.{manifest.config_hash}-smoke-seed0"


def scalars(directory):
    acc = EventAccumulator(str(directory), size_guidance={"scalars": 0})  # 0: keep all
    acc.Reload()
    return {tag: {e.step: e.value for e in acc.Scalars(tag)} for tag in acc.Tags()["scalars"]}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One maze8 one-step smoke run, made with --tensorboard: 12 RL episodes (the 10-episode
    mean has 3 points), a greedy evaluation every 4."""
    from typer.testing import CliRunner

    from practicecli.cli import app

    root = tmp_path_factory.mktemp("tb")
    results, board = root / "results", root / "board"
    args = ["run", "fig5.5", "--method", "one-step", "--profile", "smoke", "--seeds", "1",
            "--device", "cpu", "--results-dir", str(results), "--tensorboard", str(board),
            "--set", "schedule.rl_budget=12", "--set", "eval.every_episodes=4",
            "--set", "log_interval=2", "--compile", "off"]  # fmt: skip
    got = CliRunner().invoke(app, args)
    assert got.exit_code == 0, got.output
    s = store.Store(results)
    (manifest,) = s.manifests()
    return s, manifest, board


def check_against_rows(tb, rows, steps):
    train = rows[rows["kind"] == "train"]
    ep = train["episode"].to_numpy()
    ret = train["return"].to_numpy()
    assert sorted(tb["train/return"]) == list(ep)
    np.testing.assert_allclose([tb["train/return"][e] for e in ep], ret, rtol=1e-6)
    np.testing.assert_allclose(
        [tb["train/epsilon"][e] for e in ep], train["epsilon"].to_numpy(), rtol=1e-6
    )
    mean10 = stats.moving_average(ret, 10)  # NaN until 10 episodes exist
    have = ~np.isnan(mean10)
    assert sorted(tb["train/return_mean10"]) == list(ep[have])
    np.testing.assert_allclose(
        [tb["train/return_mean10"][e] for e in ep[have]], mean10[have], rtol=1e-5
    )
    assert len(mean10[have]) == 3
    evals = rows[rows["kind"] == "eval"]
    assert len(evals) == 3  # after episodes 4, 8, 12
    assert tb["eval/return"] == dict(zip(evals["episode"], evals["return"], strict=True))
    for kind, tag in (("rl", "loss/td"), ("practice", "loss/practice")):
        want = steps[steps["kind"] == kind]
        assert len(want) > 0, kind  # the smoke run logs both losses
        got = [tb[tag][g] for g in want["grad_step"]]
        np.testing.assert_allclose(got, want["loss"].to_numpy(), rtol=1e-6)


@pytest.mark.slow  # a one-step run with live scalars: seconds
def test_live_scalars_equal_the_rows(trained):
    _, manifest, board = trained
    assert [p.name for p in board.iterdir()] == [run_name(manifest)]
    tb = scalars(board / run_name(manifest))
    check_against_rows(
        tb, store.RunDir(manifest.dir).episodes(), store.RunDir(manifest.dir).steps()
    )
    rates = list(tb["perf/env_steps_per_s"].values())
    assert len(rates) == len(tb["train/return"]) - 1  # from the second episode on
    assert min(rates) > 0


@pytest.mark.slow  # a one-step run with live scalars: seconds
def test_export_writes_the_same_scalars_and_never_twice(trained, tmp_path, cli):
    s, manifest, _ = trained
    out = tmp_path / "exported"
    got = cli("export", "tensorboard", "--results-dir", s.root, "--to", out)
    assert got.exit_code == 0, got.output
    name = run_name(manifest)
    assert f"{name}: " in got.output and "(done)" in got.output
    tb = scalars(out / name)
    check_against_rows(
        tb, store.RunDir(manifest.dir).episodes(), store.RunDir(manifest.dir).steps()
    )
    (rate,) = tb["perf/env_steps_per_s"].values()  # one point: steps over training time
    wall = manifest.counters.phase_wall_s["train"]
    assert rate == pytest.approx(manifest.counters.env_step / wall, rel=1e-6)
    events = sorted(p.name for p in (out / name).iterdir())
    again = cli("export", "tensorboard", "--results-dir", s.root, "--to", out)
    assert again.exit_code == 0 and "skipped (events already there)" in again.output
    assert sorted(p.name for p in (out / name).iterdir()) == events  # nothing added


def test_without_tensorboard_the_flag_is_a_one_line_usage_error(tmp_path):
    """TensorBoard made unimportable in a fresh interpreter (as if the extra were not
    installed): exit 2, one line naming the extra, nothing written."""
    code = (
        "import sys; sys.modules['torch.utils.tensorboard'] = None; "
        "from practicecli.cli import main; sys.argv = ['practice'] + sys.argv[1:]; main()"
    )
    results = tmp_path / "results"
    args = ["run", "fig5.5", "--profile", "smoke", "--results-dir", str(results),
            "--tensorboard", str(tmp_path / "tb")]  # fmt: skip
    got = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)
    assert got.returncode == 2, got.stderr
    assert got.stderr.strip().count("\n") == 0
    assert "practicecli[tensorboard]" in got.stderr and "--tensorboard" in got.stderr
    assert "Traceback" not in got.stderr
    assert not results.exists() and not (tmp_path / "tb").exists()
