from __future__ import annotations

import json
import os

import pytest
import torch

# Two cores shared by pytest-xdist's workers (pyproject's addopts): keep the tests from
# oversubscribing them. Tests that start processes give those their own thread counts.
_WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
torch.set_num_threads(max(1, min(2, os.cpu_count() or 1) // _WORKERS))
# `practice run` runs in this process unless a test asks for workers (`--workers auto`,
# the default, would start one process per core for maze plans); tests/test_executors.py
# tests the default.
os.environ.setdefault("PRACTICE_WORKERS", "1")
# The estimates never read the developer's own rates cache (`practice bench calibrate`):
# tests that calibrate point PRACTICE_RATES_CACHE at a file of their own.
os.environ["PRACTICE_RATES_CACHE"] = os.path.join(os.devnull, "no-rates-cache.json")


@pytest.fixture
def results_dir(tmp_path):
    return tmp_path / "results"


@pytest.fixture
def results(tmp_path):
    """An empty, writable store at ``tmp_path / "r"`` (for hand-made runs)."""
    from practicecli.results.store import Store

    s = Store(tmp_path / "r")
    s.ensure_writable()
    return s


@pytest.fixture
def cli():
    """The real `practice` CLI through Typer's CliRunner."""
    from typer.testing import CliRunner

    from practicecli.cli import app

    runner = CliRunner()
    return lambda *args: runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="session")
def smoke_store(tmp_path_factory):
    """maze8 at the smoke profile, made once in this process: seeds 0 and 1 of base and
    one-step (fig5.5's methods: the CLI's compare, plot and report tests read them) and
    seed 0 of iterative and shared. Tests that only read finished runs share it; a test
    that writes into a store copies runs out of it first (``copy_smoke_runs``)."""
    from practicecli.results.store import Store
    from practicecli.run.runner import run_one
    from practicecli.specs.profiles import resolve

    store = Store(tmp_path_factory.mktemp("smoke-store"))
    store.ensure_writable()
    for method, seeds in (("base", (0, 1)), ("one-step", (0, 1)), ("iterative", (0,)),
                          ("shared", (0,))):  # fmt: skip
        for seed in seeds:
            run_one(resolve("maze8", method, "smoke"), seed, store, torch.device("cpu"))
    return store


@pytest.fixture(scope="session")
def copy_smoke_runs(smoke_store):
    """``copy(root, methods, seeds)``: the smoke store's finished runs of those methods
    and seeds, copied as they are into a store at ``root`` of a test's own."""
    import shutil

    from practicecli.results.store import Store

    def copy(root, methods, seeds=(0,)):
        dest = Store(root)
        dest.ensure_writable()
        for m in smoke_store.manifests():
            if m.method in methods and m.seed in seeds:
                assert m.dir is not None
                shutil.copytree(m.dir, dest.runs / m.dir.name)
        return dest

    return copy


@pytest.fixture
def round_rates(tmp_path, monkeypatch):
    """The packaged rates with round maze8 figures (``PRACTICE_RATES``): 1 s per RL
    step, 0.5 s per practice step, 0.01 s per random transition, 20 steps per 500-move
    episode under the default reading."""
    from practicecli.run import costs

    table = costs.rates()
    table["seconds_per_env_step"]["maze8"] = {"value": 1.0}
    table["seconds_per_practice_step"]["maze8"] = {"value": 0.5}
    table["seconds_per_collect_step"] = {"value": 0.01}
    table["steps_per_episode"]["maze8@500@eps-per-step"] = {"value": 20.0}
    path = tmp_path / "rates.json"
    path.write_text(json.dumps(table))
    monkeypatch.setenv(costs.RATES_ENV, str(path))
    return path
