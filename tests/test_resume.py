"""Exact resume: real `practice run` processes killed by real signals, then rerun.

Each method runs once uninterrupted; then again in another store, stopped by a
signal at exact points (``practicecli/run/faults.py``: the process signals itself when
it reaches an env step, a practice update, a collected transition, or halfway
through writing a checkpoint), rerun after each stop, and finally left to finish.
Every row of ``episodes.parquet`` and ``_steps.parquet`` must equal the
uninterrupted run's. Both sides are subprocesses, so they share thread counts.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd
import pytest

from practicecli.results.provenance import cpu
from practicecli.results.store import RunLock, Store

pytestmark = pytest.mark.slow  # real processes, signals, Ray: minutes

ROOT = Path(__file__).resolve().parent.parent
KILL, INT = -signal.SIGKILL, 130  # return codes: killed by SIGKILL; SIGINT handled

# figure, env, and the attempts: (PRACTICECLI_FAULT, resumes a checkpoint, return code).
# These smoke runs checkpoint only at the end of collection and of the first practice
# (checkpoint_phase_ends=costly; the wall-clock interval is 600 s), on SIGINT, and where
# a fault says CHECKPOINT,
# so every case is exact. SIGINT checkpoints where it lands and exits 130.
CASES = {
    # 6 episodes of at most 20 steps, ~120 env steps
    "base": (
        "fig5.5",
        "maze8",
        [
            ("CHECKPOINT@train:50,KILL@train:70", False, KILL),  # a mid-episode checkpoint
            ("INT@train:85", True, INT),
            ("CHECKPOINT@train:95,CHECKPOINT@train:105,KILL@checkpoint:2", True, KILL),
        ],
    ),
    # collect 200, practice 4, transfer conv, train 6 episodes
    "one-step": (
        "fig5.5",
        "maze8",
        [
            ("CHECKPOINT@collect:100,KILL@collect:150", False, KILL),  # during collection
            ("KILL@checkpoint:1", True, KILL),  # halfway through the end-of-collection one
            ("INT@practice:2", True, INT),  # during practice
            ("KILL@train:100", True, KILL),  # during RL training
        ],
    ),
    # collect, practice 4, transfer, freeze, then 2 x (train 2 episodes, practice 2)
    "iterative": (
        "fig5.10",
        "maze8",
        [
            ("INT@collect:150", False, INT),
            ("CHECKPOINT@practice:2,KILL@practice:3", True, KILL),
            ("INT@train:30", True, INT),  # the first RL spell (steps 0-40)
            ("KILL@practice:5", True, KILL),  # the first practice update of an iteration
        ],
    ),
    # train 150 steps, practice 2 on the replay, train 150, practice 2, train 100
    "shared": (
        "fig5.13",
        "breakout",
        [
            ("CHECKPOINT@train:100,KILL@train:120", False, KILL),  # mid-game: ALE state
            ("INT@practice:1", True, INT),
            ("CHECKPOINT@train:250,KILL@checkpoint:2", True, KILL),
            ("INT@train:300", True, INT),  # learning has started (step 200)
        ],
    ),
}


def command(fig: str, env: str, method: str, results: Path, *extra: str) -> list[str]:
    cmd = [sys.executable, "-m", "practicecli", "run", fig, "--env", env, "--method", method]
    cmd += ["--set", "checkpoint_phase_ends=costly"]  # smoke's default is none
    # One torch thread: the tests run two of these processes at a time on two cores,
    # and two 2-thread processes would oversubscribe them (the rows only need both
    # sides of a comparison to use the same count; another test covers the count).
    cmd += ["--threads-per-run", "1"]
    return [*cmd, "--profile", "smoke", "--device", "cpu", "--results-dir", str(results), *extra]


def practice(
    fig: str, env: str, method: str, results: Path, fault: str | None = None
) -> subprocess.CompletedProcess[str]:
    cmd = command(fig, env, method, results)
    environ = {k: v for k, v in os.environ.items() if k != "PRACTICECLI_FAULT"}
    if fault:
        environ["PRACTICECLI_FAULT"] = fault
    return subprocess.run(cmd, env=environ, capture_output=True, text=True, timeout=600)


def rows(results: Path) -> dict[str, pd.DataFrame]:
    (run,) = [d for d in (results / "runs").iterdir() if d.is_dir()]
    return {f: pd.read_parquet(run / f) for f in ("episodes.parquet", "_steps.parquet")}


def assert_same_rows(a: Path, b: Path) -> None:
    ra, rb = rows(a), rows(b)
    for name in ra:
        assert len(ra[name]) > 0
        pd.testing.assert_frame_equal(ra[name], rb[name], check_exact=True)


def _reference(method: str, root: Path) -> Path:
    """``method`` uninterrupted, in a store of its own under ``root``."""
    environ = {k: v for k, v in os.environ.items() if k != "PRACTICECLI_FAULT"}
    fig, env, _ = CASES[method]
    with (root / f"{method}.log").open("w") as log:  # no pipe to fill up
        proc = subprocess.run(
            command(fig, env, method, root / method),
            env=environ,
            stdout=subprocess.DEVNULL,
            stderr=log,
            timeout=600,
        )
    assert proc.returncode == 0, (method, (root / f"{method}.log").read_text()[-2000:])
    return root / method


def _killed(method: str, store: Path) -> list[subprocess.CompletedProcess[str]]:
    """Every attempt of ``method``'s case, each signalled at its fault, then the last
    one left to finish: the processes, in order."""
    fig, env, attempts = CASES[method]
    done = [practice(fig, env, method, store, fault) for fault, _, _ in attempts]
    return [*done, practice(fig, env, method, store)]


@pytest.fixture(scope="module")
def resumed(tmp_path_factory):
    """Every method uninterrupted (the references) and stopped at its case's points,
    two processes at a time, each with one torch thread like the runs it is compared
    with. Returns {method: (reference store, killed store, processes)}."""
    root = tmp_path_factory.mktemp("resume")
    (root / "reference").mkdir()
    with ThreadPoolExecutor(max_workers=2) as pool:
        refs = {m: pool.submit(_reference, m, root / "reference") for m in CASES}
        chains = {m: pool.submit(_killed, m, root / "killed" / m) for m in CASES}
        return {m: (refs[m].result(), root / "killed" / m, chains[m].result()) for m in CASES}


@pytest.fixture(scope="module")
def references(resumed):
    return {m: ref for m, (ref, _, _) in resumed.items()}


@pytest.mark.parametrize("method", list(CASES))
def test_killed_and_interrupted_at_every_kind_of_point_resume_exactly(method, resumed):
    ref, store, procs = resumed[method]
    *stopped, last = procs
    for (fault, resumes, rc), r in zip(CASES[method][2], stopped, strict=True):
        assert r.returncode == rc, (fault, r.returncode, r.stderr[-2000:])
        assert ("resuming" in r.stderr) == resumes, (fault, r.stderr[-2000:])
        if rc == INT:
            line = r.stderr.strip().splitlines()[-1]
            assert line.startswith("interrupted by SIGINT:"), line
            assert "rerun the same command to resume" in line
    assert last.returncode == 0, last.stderr[-2000:]
    assert "resuming" in last.stderr
    assert_same_rows(ref, store)
    (run,) = (store / "runs").iterdir()
    assert not list(run.glob(".*.tmp*")), "a partial checkpoint was left behind"
    assert not (run / "_checkpoint.pt").exists()  # a finished run keeps no checkpoint


def test_sigterm_from_outside_exits_143_and_resumes_exactly(references, tmp_path):
    store = tmp_path / "terminated"
    cmd = command("fig5.5", "maze8", "base", store)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(store.glob("runs/*/_manifest.json")):  # the engine is running
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 143, stderr[-2000:]
    assert "interrupted by SIGTERM" in stderr
    r = practice("fig5.5", "maze8", "base", store)
    assert r.returncode == 0 and "resuming" in r.stderr
    assert_same_rows(references["base"], store)
    # two sessions, both on this CPU; their wall times add up to the run's
    (m,) = Store(store).manifests()
    assert [s["cpu"] for s in m.sessions] == [cpu()] * 2
    # each session names the code it ran: a commit of this checkout (its HEAD when the
    # process started), the last one the manifest's
    commits = [s["commit"] for s in m.sessions]
    assert commits[-1] == m.git_commit and len(commits) == 2
    for c in commits:
        assert re.fullmatch("[0-9a-f]{40}", c), c
        found = subprocess.run(["git", "cat-file", "-e", f"{c}^{{commit}}"], cwd=ROOT)
        assert found.returncode == 0, f"{c} is not a commit of this checkout"
    first, second = m.sessions
    assert first["wall_s_before"] == 0 and second["wall_s_before"] == first["wall_s"] > 0
    assert first["wall_s"] + second["wall_s"] == pytest.approx(m.wall_s, abs=0.01)


def test_a_locked_run_is_skipped_or_waited_for(references, tmp_path):
    """Another process holds the run's lock: skip it and say so; --wait waits."""
    store = tmp_path / "locked"
    run_dir = store / "runs" / next((references["base"] / "runs").iterdir()).name
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from pathlib import Path;"
            " from practicecli.results.store import RunLock;"
            "lock = RunLock(Path(sys.argv[1])); lock.acquire(); print('held', flush=True);"
            "time.sleep(600)",
            str(run_dir),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        assert RunLock(run_dir).holder()["pid"] == holder.pid
        r = practice("fig5.5", "maze8", "base", store)
        assert r.returncode == 0
        assert f"another process runs it (pid {holder.pid}" in r.stderr
        assert "locked" in r.stdout
        assert not (run_dir / "episodes.parquet").exists()  # nothing was written
        status = subprocess.run(
            [sys.executable, "-m", "practicecli", "status", "--results-dir", str(store)],
            capture_output=True,
            text=True,
            env={**os.environ, "COLUMNS": "250"},
        )
        assert "running" in status.stdout and f"pid {holder.pid}" in status.stdout
        waiter = subprocess.Popen(
            command("fig5.5", "maze8", "base", store, "--wait"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        # Handshake: the waiter says it is waiting (stderr) before the holder lets go,
        # however long it takes to import torch and reach the lock on a loaded machine.
        assert waiter.stderr is not None
        seen = []
        for line in waiter.stderr:
            seen.append(line)
            if "waiting" in line:
                break
        assert any("waiting" in ln for ln in seen), "".join(seen)
        assert waiter.poll() is None  # still waiting for the lock
        holder.kill()  # the kernel drops a dead holder's lock
        _, rest = waiter.communicate(timeout=300)
        assert waiter.returncode == 0, "".join(seen) + rest
    finally:
        holder.kill()
    assert_same_rows(references["base"], store)


def test_two_processes_on_one_store_run_each_run_once(references, tmp_path):
    store = tmp_path / "shared-store"
    cmd = command("fig5.5", "maze8", "base", store)
    procs = [
        subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0]
    statuses = sorted(
        next(s for s in ("done", "locked", "skipped") if f"│ {s}" in o) for o, _ in outs
    )
    assert statuses in (["done", "locked"], ["done", "skipped"])
    assert_same_rows(references["base"], store)


def _run_cli(
    results: Path, *args: str, fault: str | None = None
) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "practicecli", "run", "fig5.5", "--method", "base", *args]
    cmd += ["--profile", "smoke", "--device", "cpu", "--results-dir", str(results)]
    environ = {
        k: v for k, v in os.environ.items() if k not in ("PRACTICECLI_FAULT", "PRACTICE_WORKERS")
    }
    if fault:
        environ["PRACTICECLI_FAULT"] = fault
    return subprocess.run(cmd, env=environ, capture_output=True, text=True, timeout=900)


def _seed0_rows(results: Path) -> dict[str, pd.DataFrame]:
    (run,) = (results / "runs").glob("*-s0")
    return {f: pd.read_parquet(run / f) for f in ("episodes.parquet", "_steps.parquet")}


def test_a_run_started_in_a_one_thread_worker_resumes_alone_with_one_thread(tmp_path):
    """A run starts in a 1-thread local worker (--workers 2 on 2 cores) and is killed
    mid-training; it is then resumed as the only run (in the driver, which would use
    every core): it computes with the 1 thread it started with, and every row equals an
    uninterrupted 1-thread run's."""
    ref, store = tmp_path / "ref", tmp_path / "store"
    with ThreadPoolExecutor(max_workers=1) as pool:  # the reference beside the killed run
        uninterrupted = pool.submit(
            _run_cli, ref, "--seeds", "1", "--workers", "1", "--threads-per-run", "1"
        )
        r = _run_cli(
            store, "--seeds", "1", "--workers", "2", fault="CHECKPOINT@train:50,KILL@train:70"
        )
        assert uninterrupted.result().returncode == 0, uninterrupted.result().stderr
    assert r.returncode == 1 and "worker process died" in r.stderr, r.stderr
    (manifest,) = (store / "runs").glob("*-s0/_manifest.json")
    import json

    assert json.loads(manifest.read_text())["arithmetic"]["torch_threads"] == 1
    r = _run_cli(store, "--seeds", "1")  # the lone run: in the driver, 2 threads by default
    assert r.returncode == 0, r.stderr
    assert "resuming" in r.stderr
    assert "resumes with the 1 torch thread(s) it started with, not 2" in r.stderr
    a, b = _seed0_rows(ref), _seed0_rows(store)
    for name in a:
        pd.testing.assert_frame_equal(a[name], b[name], check_exact=True)


def test_a_compiled_run_resumes_compiled(tmp_path):
    """A run started with --compile on and killed resumes compiled although the resuming
    command says --compile off; its rows equal an uninterrupted compiled run's."""
    ref, store = tmp_path / "ref", tmp_path / "store"
    one = ("--seeds", "1", "--workers", "1", "--threads-per-run", "1")
    with ThreadPoolExecutor(max_workers=1) as pool:  # the reference beside the killed run
        uninterrupted = pool.submit(_run_cli, ref, *one, "--compile", "on")
        r = _run_cli(store, *one, "--compile", "on", fault="CHECKPOINT@train:60,KILL@train:80")
        assert uninterrupted.result().returncode == 0, uninterrupted.result().stderr
    assert r.returncode == -signal.SIGKILL
    r = _run_cli(store, *one, "--compile", "off")
    assert r.returncode == 0, r.stderr
    assert "resumes with the DQN update compiled as it started (compile=off)" in r.stderr
    a, b = _seed0_rows(ref), _seed0_rows(store)
    for name in a:
        pd.testing.assert_frame_equal(a[name], b[name], check_exact=True)
