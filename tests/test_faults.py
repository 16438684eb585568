"""Faults inside a run, through the real CLI in this process: a corrupt checkpoint, a
diverging loss, a full disk, and what `practice status` says about each."""

from __future__ import annotations

import errno
import io
import json

import pandas as pd
import pytest
import torch

from practicecli.cli import status
from practicecli.results import files, store
from practicecli.results.store import CHECKPOINT, CHECKPOINT_PREV, Store
from practicecli.run import faults
from practicecli.run.runner import run_one
from practicecli.specs.profiles import resolve

CPU = torch.device("cpu")
SMOKE = ["--profile", "smoke", "--device", "cpu"]


def spec(method, **overrides):
    return resolve("maze8", method, "smoke", {k: str(v) for k, v in overrides.items()})


def run_dir_of(root, method, **overrides):
    return Store(root).run_dir(spec(method, **overrides), 0).path


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Uninterrupted one-step and base runs, in this process (same threads as the CLI)."""
    s = Store(tmp_path_factory.mktemp("reference"))
    s.ensure_writable()
    for method in ("base", "one-step"):
        run_one(spec(method), 0, s, CPU)
    return s


def episodes(root, method):
    return store.RunDir(run_dir_of(root, method)).episodes()


def one_line(output: str) -> str:
    lines = [ln for ln in output.strip().splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, output
    assert "Traceback" not in output
    return lines[0]


def verified(path) -> bool:
    digest = path.with_name(path.name + ".sha256")
    return digest.exists() and digest.read_text().strip() == files.file_checksum(path)


@pytest.mark.slow  # real runs killed, damaged and resumed: seconds each
@pytest.mark.parametrize("damage", ["flip", "truncate"])
def test_corrupt_checkpoint_falls_back_to_the_previous_one(
    damage, cli, tmp_path, monkeypatch, reference
):
    root = tmp_path / "R"
    monkeypatch.setattr(faults, "_FAULTS", faults._parse("CHECKPOINT@train:60,INT@train:100"))
    r = cli("run", "fig5.5", "--method", "base", *SMOKE, "--results-dir", root)
    assert r.exit_code == 130, r.output
    d = run_dir_of(root, "base")
    ckpt = d / CHECKPOINT
    assert verified(ckpt) and verified(d / CHECKPOINT_PREV)
    data = bytearray(ckpt.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0xFF
    else:
        data = data[: len(data) // 2]
    ckpt.write_bytes(bytes(data))
    monkeypatch.setattr(faults, "_FAULTS", None)
    r = cli("run", "fig5.5", "--method", "base", *SMOKE, "--results-dir", root)
    assert r.exit_code == 0, r.output
    assert f"warning: {ckpt} not used: its checksum does not match" in r.output
    assert f"from {CHECKPOINT_PREV}" in r.output  # the step-60 checkpoint
    pd.testing.assert_frame_equal(episodes(root, "base"), episodes(reference.root, "base"))


def test_a_diverging_loss_stops_the_run_and_keeps_the_last_good_checkpoint(
    cli, tmp_path, monkeypatch
):
    root = tmp_path / "R"
    # Updates begin at step 50; a learning rate of 1e6 makes the loss NaN within 10.
    monkeypatch.setattr(faults, "_FAULTS", faults._parse("CHECKPOINT@train:30"))
    r = cli(
        "run", "fig5.5", "--method", "base", *SMOKE, "--results-dir", root, "--set", "dqn.lr=1e6"
    )
    assert r.exit_code == 1
    line = one_line(r.output)
    assert "loss became nan" in line and "last good checkpoint is kept" in line
    d = run_dir_of(root, "base", **{"dqn.lr": "1e6"})
    m = json.loads((d / "_manifest.json").read_text())
    assert m["status"] == "failed" and "nan" in m["error"]
    assert verified(d / CHECKPOINT)
    state = torch.load(d / CHECKPOINT, weights_only=True)
    assert state["counters"]["env_step"] == 30
    assert all(torch.isfinite(v).all() for v in state["q_net"].values())
    assert cli("status", "--results-dir", root).output.strip().endswith("1 failed")
    (row,) = status.run_states(Store(root))
    assert row["state"] == "failed" and "loss became nan" in row["detail"]


def test_a_run_that_diverges_before_any_checkpoint_says_a_rerun_starts_over(cli, tmp_path):
    root = tmp_path / "R"
    r = cli(
        "run", "fig5.5", "--method", "base", *SMOKE, "--results-dir", root, "--set", "dqn.lr=1e6"
    )  # fmt: skip
    assert r.exit_code == 1
    line = one_line(r.output)
    assert "loss became nan" in line and "no checkpoint had been taken yet" in line, line
    assert "checkpoint is kept" not in line
    d = run_dir_of(root, "base", **{"dqn.lr": "1e6"})
    assert not (d / CHECKPOINT).exists() and not (d / CHECKPOINT_PREV).exists()
    m = json.loads((d / "_manifest.json").read_text())
    assert m["status"] == "failed" and "a rerun starts over" in m["error"]


@pytest.mark.slow  # real runs killed, damaged and resumed: seconds each
def test_a_full_disk_ends_cleanly_and_the_run_resumes(cli, tmp_path, monkeypatch, reference):
    """ENOSPC halfway through the second checkpoint (end of the first practice)."""
    real_save = torch.save
    calls = []

    def save(obj, f, *args, **kwargs):
        if isinstance(f, io.BytesIO):  # the torso snapshots: in memory
            return real_save(obj, f, *args, **kwargs)
        calls.append(f)
        if len(calls) == 2:
            f.write(b"\0" * 65536)
            raise OSError(errno.ENOSPC, "No space left on device", f.name)
        return real_save(obj, f, *args, **kwargs)

    monkeypatch.setattr(torch, "save", save)
    root = tmp_path / "R"
    costly = ["--set", "checkpoint_phase_ends=costly"]  # after collection and 1st practice
    r = cli("run", "fig5.5", "--method", "one-step", *SMOKE, *costly, "--results-dir", root)
    assert r.exit_code == 1
    line = one_line(r.output)
    assert "no space left on device while writing" in line and "rerun the same command" in line
    d = run_dir_of(root, "one-step")
    assert not list(d.glob(".*tmp*")), "a partial file was left behind"
    assert not (d / CHECKPOINT).exists() and verified(d / CHECKPOINT_PREV)
    m = json.loads((d / "_manifest.json").read_text())
    assert m["status"] == "failed" and "no space left" in m["error"]
    monkeypatch.setattr(torch, "save", real_save)
    r = cli("run", "fig5.5", "--method", "one-step", *SMOKE, *costly, "--results-dir", root)
    assert r.exit_code == 0, r.output
    assert "resuming" in r.output
    pd.testing.assert_frame_equal(episodes(root, "one-step"), episodes(reference.root, "one-step"))


@pytest.mark.slow  # real runs killed, damaged and resumed: seconds each
def test_status_tells_every_state_apart(cli, tmp_path, monkeypatch):
    root = tmp_path / "R"
    assert cli("run", "fig5.5", "--method", "base", *SMOKE, "--results-dir", root).exit_code == 0
    monkeypatch.setattr(faults, "_FAULTS", faults._parse("INT@practice:2"))
    costly = ["--set", "checkpoint_phase_ends=costly"]  # after collection and 1st practice
    r = cli("run", "fig5.5", "--method", "one-step", *SMOKE, *costly, "--results-dir", root)
    assert r.exit_code == 130
    monkeypatch.setattr(faults, "_FAULTS", None)

    class Crash(Exception):
        pass

    class CrashAfterAnEpisode:  # what SIGKILL leaves: a "running" manifest, no lock
        def phase_started(self, *args):
            pass

        def advance(self, amount=1):
            pass

        def note(self, message):
            pass

        def episode_done(self, row):
            raise Crash

    killed = spec("base", **{"env.max_episode_steps": "30"})
    with pytest.raises(Crash):
        run_one(killed, 0, Store(root), CPU, CrashAfterAnEpisode())
    running = spec("base", **{"env.max_episode_steps": "25"})
    lock = Store(root).run_dir(running, 0).lock()
    assert lock.acquire()
    try:
        r = cli("status", "--results-dir", root)
        states = {row["run"]: row for row in status.run_states(Store(root))}
    finally:
        lock.release()
    assert r.exit_code == 0, r.output
    by_method = {(row["method"], row["state"]) for row in states.values() if "method" in row}
    assert ("base", "done") in by_method
    base = next(
        row for row in states.values() if row.get("method") == "base" and row["state"] == "done"
    )
    assert (base["profile"], base["reading"]) == ("smoke", "eps-per-step")  # CLI defaults
    assert "smoke, eps-per-step" in r.output  # the column tells profiles and readings apart
    assert ("one-step", "interrupted") in by_method
    one_step = next(row for row in states.values() if row.get("method") == "one-step")
    assert "by SIGINT at phase 2/4 (practice 4 steps (practice memory)), 2/4" in one_step["detail"]
    gone = states[Store(root).run_dir(killed, 0).name]
    assert gone["state"] == "interrupted" and "process gone" in gone["detail"]
    held = states[Store(root).run_dir(running, 0).name]
    assert held["state"] == "running" and "pid" in held["detail"]
    last = r.output.strip().splitlines()[-1]
    assert set(last.split(", ")) == {"1 running", "2 interrupted", "1 done"}
