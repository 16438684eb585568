"""Executors: the same rows from one process, from local workers, and from Ray tasks.

Ray runs for real, on this machine's loopback only: the test checks with ``ss -ltn``
that everything it starts listens on 127.0.0.1, and shuts it down itself.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

BASE = ["fig5.5", "--method", "base", "--seeds", "2", "--profile", "smoke", "--device", "cpu"]


def practice(*args: object) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "practicecli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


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


def test_two_local_workers_give_the_rows_of_one(one_worker, tmp_path):
    root = tmp_path / "R"
    r = practice("run", *BASE, "--results-dir", root, "--workers", 2, "--threads-per-run", 1)
    assert r.returncode == 0, r.stderr
    assert_same(one_worker, root)
    for m in root.glob("runs/*/_manifest.json"):
        assert json.loads(m.read_text())["torch_threads"] == 1


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_ray_cluster_started_by_hand_gives_the_same_rows(one_worker, tmp_path):
    """`ray start --head` on loopback, then `practice run ... --executor ray --address`."""
    port = free_port()
    env = {**os.environ, "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
    ray_bin = str(Path(sys.executable).with_name("ray"))
    before = listening()
    start = [ray_bin, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}"]
    start += ["--num-cpus=2", "--include-dashboard=false", "--object-store-memory=80000000"]
    # the dashboard agent's fixed default port (52365) may be taken on a busy machine
    start += [f"--dashboard-agent-listen-port={free_port()}"]
    started = subprocess.run(start, env=env, capture_output=True, text=True, timeout=120)
    try:
        assert started.returncode == 0, (started.stdout + started.stderr)[-3000:]
        opened = listening() - before
        assert any(a.endswith(f"127.0.0.1]:{port}") or a == f"127.0.0.1:{port}" for a in opened)
        assert all(loopback(a) for a in opened), f"Ray listens beyond loopback: {opened}"
        root = tmp_path / "R"
        r = practice("run", *BASE, "--results-dir", root, "--executor", "ray",
                     "--address", f"127.0.0.1:{port}")  # fmt: skip
        assert r.returncode == 0, r.stderr[-3000:]
    finally:
        subprocess.run([ray_bin, "stop", "--force"], env=env, capture_output=True, timeout=120)
    assert_same(one_worker, root)


def listening() -> set[str]:
    out = subprocess.run(["ss", "-ltnH"], capture_output=True, text=True, check=True).stdout
    return {line.split()[3] for line in out.splitlines()}


def loopback(address: str) -> bool:
    host = address.rsplit(":", 1)[0].strip("[]")
    return host in ("127.0.0.1", "::1", "::ffff:127.0.0.1")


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
