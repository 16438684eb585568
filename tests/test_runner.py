"""One run in a store: a finished run is skipped, a held one is not run twice, a
diverged one records why and keeps its last good checkpoint."""

from __future__ import annotations

import os

import pytest
import torch

from practicecli.errors import RunFailure
from practicecli.run.runner import run_one
from practicecli.specs.profiles import resolve

CPU = torch.device("cpu")


def smoke(method, **overrides):
    return resolve("maze8", method, "smoke", {k: str(v) for k, v in overrides.items()})


def test_finished_run_is_skipped_and_manifest_is_complete(smoke_store):
    r = run_one(smoke("base"), 0, smoke_store, CPU)
    assert r.status == "skipped"
    m = smoke_store.run_dir(smoke("base"), 0).manifest()
    assert m is not None and m.status == "done"
    assert m.spec == smoke("base") and m.run_spec() is m.spec  # a RunSpec, read back whole
    assert {"torch", "gymnasium", "python"} <= set(m.versions)
    assert m.counters.episode == 6 and m.episodes == 6


def test_a_run_held_by_another_process_is_left_to_it(results):
    spec = smoke("base")
    held = results.run_dir(spec, 0).lock()
    assert held.acquire()  # this process stands for the other one
    try:
        r = run_one(spec, 0, results, CPU)
    finally:
        held.release()
    assert r.status == "locked" and r.episodes == 0 and str(os.getpid()) in (r.holder or "")
    assert results.run_dir(spec, 0).manifest() is None  # nothing written for it


def test_a_diverged_run_records_failed_and_says_what_it_kept(results):
    spec = smoke("base", **{"dqn.lr": "1e6"})
    with pytest.raises(
        RunFailure,
        match=r"the rl loss became nan at gradient step 10; stopped \(no checkpoint had been",
    ):
        run_one(spec, 0, results, CPU)
    m = results.run_dir(spec, 0).manifest()
    assert m is not None and m.status == "failed" and "loss became" in (m.error or "")
