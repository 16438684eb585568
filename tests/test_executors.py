"""Executors: the same rows from one process, from local workers, and from Ray tasks.

Ray runs for real, on this machine's loopback only: the test checks with ``ss -ltn``
that everything it starts listens on 127.0.0.1, and shuts it down itself.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.slow  # real processes, signals, Ray: minutes

BASE = ["fig5.5", "--method", "base", "--seeds", "2", "--profile", "smoke", "--device", "cpu"]


def practice(*args: object, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "practicecli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)


def all_rows(root: Path) -> dict[str, pd.DataFrame]:
    out = {}
    for d in sorted((root / "runs").iterdir()):
        for f in ("episodes.parquet", "_steps.parquet"):
            out[f"{d.name}/{f}"] = pd.read_parquet(d / f)
    return out


def assert_same(a: Path, b: Path) -> None:
    ra, rb = all_rows(a), all_rows(b)
    assert sorted(ra) == sorted(rb) and len(ra) == 4
    for key in ra:
        pd.testing.assert_frame_equal(ra[key], rb[key], check_exact=True)


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    """The reference: both seeds one after the other, in one process, one thread each."""
    root = tmp_path_factory.mktemp("one") / "R"
    r = practice("run", *BASE, "--results-dir", root, "--threads-per-run", 1)
    assert r.returncode == 0, r.stderr
    return root


def test_the_default_runs_maze_seeds_side_by_side_with_one_thread_each(one_worker, tmp_path):
    """No --workers: `auto`, two worker processes on this project's 2 cores, one thread
    each; the rows equal the one-process reference's, which also used one thread."""
    root = tmp_path / "R"
    env = {k: v for k, v in os.environ.items() if k != "PRACTICE_WORKERS"}
    cmd = [sys.executable, "-m", "practicecli", "run", *BASE, "--results-dir", str(root)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    assert_same(one_worker, root)
    manifests = root.glob("runs/*/_manifest.json")
    threads = {json.loads(m.read_text())["torch_threads"] for m in manifests}
    assert threads == {1}  # in this process it would have been every core


def _signal_the_driver_mid_run(args: list[object], runs: Path, sig: str) -> None:
    """Start `practice run ARGS` with two workers, signal the driver alone once both runs
    are training, and check every worker exits with its run checkpointed."""
    import signal

    from practicecli.results.store import RunLock

    cmd = [sys.executable, "-m", "practicecli", "run", *map(str, args)]
    driver = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    holders: list[int] = []
    while time.monotonic() < deadline and len(holders) < 2:
        time.sleep(0.5)
        found = [RunLock(d).holder() for d in sorted(runs.glob("maze8-*"))]
        holders = [h["pid"] for h in found if h and "pid" in h]
    assert len(holders) == 2, "both runs should be going"
    assert driver.pid not in holders  # the runs are in the workers

    # Both engines have started or resumed (each writes "running" into its manifest
    # first), however loaded the machine: the signal then finds both runs in progress.
    def running() -> int:
        found = 0
        for m in runs.glob("maze8-*/_manifest.json"):
            with contextlib.suppress(json.JSONDecodeError, KeyError):
                found += json.loads(m.read_text())["status"] == "running"
        return found

    while time.monotonic() < deadline and running() < 2:
        time.sleep(0.1)
    assert running() == 2, "both engines should be running"
    driver.send_signal(getattr(signal, sig))
    _, stderr = driver.communicate(timeout=600)
    if sig == "SIGINT":
        assert driver.returncode == 130, stderr
        assert "interrupted by SIGINT" in stderr
    deadline = time.monotonic() + 60
    alive = set(holders)
    while alive and time.monotonic() < deadline:
        time.sleep(0.5)
        for pid in list(alive):
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                alive.discard(pid)
    assert not alive, f"{sig}: workers {sorted(alive)} outlived their driver"
    for d in runs.glob("maze8-*"):
        manifest = json.loads((d / "_manifest.json").read_text())
        assert manifest["status"] == "interrupted", (sig, manifest["status"])
        # SIGINT is passed on as it came; an orphaned worker sends itself SIGTERM
        expected = "SIGINT" if sig == "SIGINT" else "SIGTERM"
        assert str(manifest["error"]).startswith(f"{expected} at "), manifest["error"]
        assert RunLock(d).holder() is None


def test_a_signal_to_the_driver_alone_stops_its_workers_at_a_checkpoint(tmp_path):
    """`kill -INT` of the driver (not of its process group) is passed on to the workers;
    after a SIGKILL of the driver each worker sees it is orphaned. Either way every run
    checkpoints and its worker exits, no lock is left held; the rerun resumes both."""
    root = tmp_path / "R"
    three = [a if a != "2" else "3" for a in BASE]  # seed 2 waits, queued in the pool
    # 10 episodes (200 env steps, 150 updates: seconds a run): each signal is sent as
    # soon as both engines run, and an orphaned worker notices within a second, so
    # neither run can finish first
    args = [*three, "--results-dir", root, "--workers", 2, "--set", "schedule.rl_budget=10"]
    _signal_the_driver_mid_run(args, root / "runs", "SIGINT")
    _signal_the_driver_mid_run(args, root / "runs", "SIGKILL")  # after resuming once
    assert len(list((root / "runs").glob("maze8-*"))) == 2  # seed 2 was never started
    r = practice("run", *args)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("resuming maze8-base-") == 2, r.stderr
    runs = sorted((root / "runs").glob("maze8-*"))
    assert len(runs) == 3
    for d in runs:
        assert json.loads((d / "_manifest.json").read_text())["status"] == "done"
        assert len(pd.read_parquet(d / "episodes.parquet")) == 10


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_ray_cluster_started_by_hand_gives_the_same_rows(one_worker, tmp_path):
    """`ray start --head` on loopback, then `practice run ... --executor ray --address`.
    Ray 2.61 refuses to start a head without an authentication token: the head and the
    driver get the same one, as every node of a real cluster must, and a driver without
    it is told so in one line."""
    port = free_port()
    token = secrets.token_hex(32)  # what `ray get-auth-token --generate` makes
    env = {**os.environ, "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_AUTH_TOKEN": token}
    ray_bin = str(Path(sys.executable).with_name("ray"))
    before = listening()
    start = [ray_bin, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}"]
    start += ["--num-cpus=2", "--include-dashboard=false", "--object-store-memory=80000000"]
    # the dashboard agent's fixed default port (52365) may be taken on a busy machine
    start += [f"--dashboard-agent-listen-port={free_port()}"]
    started = subprocess.run(start, env=env, capture_output=True, text=True, timeout=300)
    try:
        assert started.returncode == 0, (started.stdout + started.stderr)[-3000:]
        opened = listening() - before
        assert any(a.endswith(f"127.0.0.1]:{port}") or a == f"127.0.0.1:{port}" for a in opened)
        assert all(loopback(a) for a in opened), f"Ray listens beyond loopback: {opened}"
        root = tmp_path / "R"
        join = ["run", *BASE, "--results-dir", root, "--executor", "ray", "--address"]
        without = {k: v for k, v in env.items() if k != "RAY_AUTH_TOKEN"}
        r = practice(*join, f"127.0.0.1:{port}", env=without)
        assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr[-3000:]
        assert f"--address 127.0.0.1:{port}: cannot join the Ray cluster" in r.stderr
        assert not (root / "runs").exists() or not any((root / "runs").iterdir())
        r = practice(*join, f"127.0.0.1:{port}", env=env)
        assert r.returncode == 0, r.stderr[-3000:]
    finally:
        subprocess.run([ray_bin, "stop", "--force"], env=env, capture_output=True, timeout=300)
    assert_same(one_worker, root)


def listening() -> set[str]:
    out = subprocess.run(["ss", "-ltnH"], capture_output=True, text=True, check=True).stdout
    return {line.split()[3] for line in out.splitlines()}


def loopback(address: str) -> bool:
    host = address.rsplit(":", 1)[0].strip("[]")
    return host in ("127.0.0.1", "::1", "::ffff:127.0.0.1")


def ray_processes() -> set[int]:
    out = subprocess.run(["pgrep", "-f", "raylet|gcs_server"], capture_output=True, text=True)
    return {int(p) for p in out.stdout.split()}


def test_the_clis_private_ray_listens_on_loopback_and_is_shut_down(one_worker, tmp_path):
    """`--executor ray` without --address starts its own Ray: every socket it listens on
    is on 127.0.0.1 (sampled with ss -ltn while it runs), nothing of it is left after,
    and its rows equal the local executor's."""
    import threading

    root = tmp_path / "R"
    before, procs_before = listening(), ray_processes()
    seen: set[str] = set()
    cmd = [sys.executable, "-m", "practicecli", "run", *BASE, "--results-dir", str(root)]
    proc = subprocess.Popen(
        [*cmd, "--executor", "ray", "--cpus-per-run", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"},
    )

    def sample() -> None:
        while proc.poll() is None:
            seen.update(listening() - before)
            time.sleep(0.1)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    out, err = proc.communicate(timeout=600)
    sampler.join(timeout=5)
    assert proc.returncode == 0, err
    assert "Ray, device cpu" in out
    assert seen, "no listening socket was seen while Ray ran"
    assert all(loopback(a) for a in seen), f"Ray listened beyond loopback: {sorted(seen)}"
    deadline = time.monotonic() + 60  # ray.shutdown() returns before its processes exit
    while time.monotonic() < deadline and (listening() - before or ray_processes() - procs_before):
        time.sleep(0.2)
    assert listening() - before == set(), "a listener outlived the command"
    assert ray_processes() - procs_before == set(), "Ray processes outlived the command"
    assert_same(one_worker, root)


@pytest.fixture(scope="module")
def ray_on_loopback():
    # Read when Ray is imported: without it Ray swaps 127.0.0.1 for this machine's address.
    os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    import ray  # the test extra installs it

    before = listening()
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        _node_ip_address="127.0.0.1",
        object_store_memory=80 * 1024 * 1024,
        log_to_driver=False,
    )
    try:
        opened = listening() - before
        assert opened, "Ray opened no listening socket?"
        assert all(loopback(a) for a in opened), f"Ray listens beyond loopback: {opened}"
        yield ray
    finally:
        ray.shutdown()


def test_ray_tasks_give_the_rows_of_the_local_executor(ray_on_loopback, one_worker, tmp_path, cli):
    root = tmp_path / "R"
    r = cli("run", *BASE, "--results-dir", root, "--executor", "ray", "--cpus-per-run", 1)
    assert r.exit_code == 0, r.output
    assert "Ray, device cpu" in r.output
    assert_same(one_worker, root)


def test_a_killed_ray_worker_is_retried_and_resumes(ray_on_loopback, one_worker, tmp_path, cli):
    """SIGKILL the worker running seed 0 once it has a checkpoint; Ray retries the task,
    which resumes from that checkpoint and ends with the undisturbed run's rows."""
    import threading

    root = tmp_path / "R"
    killed: list[int] = []

    def killer() -> None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not killed:
            # renamed into place only once complete and its checksum written
            for ckpt in root.glob("runs/*-s0/_checkpoint.pt"):
                pid = json.loads((ckpt.parent / "_lock").read_text())["pid"]
                os.kill(pid, 9)
                killed.append(pid)
            time.sleep(0.05)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    r = cli(
        "run", *BASE, "--results-dir", root, "--executor", "ray", "--cpus-per-run", 1,
        "--set", "checkpoint_interval_s=1",
    )  # fmt: skip
    thread.join(timeout=5)
    assert killed, "the worker was never killed"
    assert r.exit_code == 0, r.output
    assert "resuming" in r.output  # the retried task took up the checkpoint
    assert_same(one_worker, root)
