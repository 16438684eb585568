"""The greedy evaluations: every few episodes on a second environment, never in the
replay, apart from training (the final evaluation: tests/test_atari100k.py)."""

from __future__ import annotations

import pytest
import torch
from test_readings import smoke

from practicecli.results.store import Store
from practicecli.run.engine import Engine
from practicecli.run.runner import run_one

CPU = torch.device("cpu")


@pytest.mark.slow  # two runs end to end: seconds
def test_eval_rows_are_greedy_never_stored_and_leave_training_rows_alone(tmp_path):
    store = Store(tmp_path)
    store.ensure_writable()
    plain = smoke("base")
    evald = smoke("base", **{"eval.every_episodes": 2, "eval.episodes": 2})
    assert evald.reading == "custom"
    run_one(plain, 0, store, CPU)
    added = []
    eng = Engine(evald, 0, store.run_dir(evald, 0), CPU)
    real_add = eng.learner.replay.add
    eng.learner.replay.add = lambda *a, **k: (added.append(1), real_add(*a, **k))  # type: ignore[method-assign]
    eng.run()
    df = store.run_dir(evald, 0).episodes()
    train, ev = df[df["kind"] == "train"], df[df["kind"] == "eval"]
    # Only training transitions entered the replay: 6 episodes of 20 moves.
    assert len(added) == 120 == int(train["length"].sum())
    # After episodes 2, 4 and 6: two greedy episodes each, at ε = 0.
    assert ev["episode"].tolist() == [2, 2, 4, 4, 6, 6] and (ev["epsilon"] == 0).all()
    # Their moves count as interactions, not RL steps.
    assert (ev["env_step"].to_numpy() == [40, 40, 80, 80, 120, 120]).all()
    assert int(df["env_interactions"].max()) == 120 + int(ev["length"].sum())
    # Training rows are those of the same run without evaluation, except the counter.
    ref = store.run_dir(plain, 0).episodes()
    cols = ["episode", "env_step", "return", "length", "epsilon"]
    assert train[cols].reset_index(drop=True).equals(ref[cols])
    assert set(df["reading"]) == {"custom"} and set(ref["reading"]) == {"literal"}
    assert set(ref["kind"]) == {"train"}
