from __future__ import annotations

import os

import pytest
import torch

# Two cores: keep tests from oversubscribing them.
torch.set_num_threads(min(2, os.cpu_count() or 1))
# `practice run` runs in this process unless a test asks for workers (`--workers auto`,
# the default, would start one process per core for maze plans); tests/test_executors.py
# tests the default.
os.environ.setdefault("PRACTICE_WORKERS", "1")


@pytest.fixture
def results_dir(tmp_path):
    return tmp_path / "results"


@pytest.fixture
def cli():
    """The real `practice` CLI through Typer's CliRunner."""
    from typer.testing import CliRunner

    from practicecli.cli import app

    runner = CliRunner()
    return lambda *args: runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="session")
def smoke_store(tmp_path_factory):
    """Seed 0 of every method on maze8 at the smoke profile, in this process: shared by
    the tests that only read finished runs (test_engine, test_costs)."""
    from practicecli.profiles import resolve
    from practicecli.runner import run_one
    from practicecli.store import Store

    store = Store(tmp_path_factory.mktemp("smoke-store"))
    store.ensure_writable()
    for method in ("base", "one-step", "iterative", "shared"):
        run_one(resolve("maze8", method, "smoke"), 0, store, torch.device("cpu"))
    return store
