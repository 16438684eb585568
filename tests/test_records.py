"""What a run records (practicecli/run/records.py): loss rows averaged over the logging
interval, training returns without the greedy evaluations, and their state."""

from __future__ import annotations

import pytest
import torch

from practicecli.errors import RunFailure
from practicecli.results.rows import Counters
from practicecli.run.records import RunRecords
from practicecli.specs.profiles import resolve

CPU = torch.device("cpu")


def records(log_interval: str = "4") -> RunRecords:
    spec = resolve("maze8", "base", "smoke", {"log_interval": log_interval}, "careful")
    return RunRecords(spec, 3, CPU)


def test_a_loss_row_is_the_mean_of_its_interval():
    r, c = records("4"), Counters(env_step=40, phase=2)
    for x in (1.0, 2.0, 3.0):
        r.log_loss("rl", torch.tensor(x), 3, 0.5, c, "run")
    assert r.step_rows == []  # three of four: nothing yet
    r.log_loss("rl", torch.tensor(6.0), 4, 0.25, c, "run")
    assert r.step_rows == [
        {"kind": "rl", "phase": 2, "env_step": 40, "grad_step": 4, "loss": 3.0, "epsilon": 0.25}
    ]  # (1 + 2 + 3 + 6) / 4
    r.log_loss("practice", torch.tensor(8.0), 1, float("nan"), c, "run")
    assert len(r.step_rows) == 1  # each kind has its own interval


def test_an_interval_survives_a_state_round_trip_and_a_nan_stops_the_run():
    r, c = records("2"), Counters()
    r.log_loss("rl", torch.tensor(1.0), 1, 0.1, c, "run")
    again = records("2")
    again.load_state(r.state())
    again.log_loss("rl", torch.tensor(5.0), 2, 0.1, c, "run")
    assert again.step_rows[-1]["loss"] == 3.0  # the first loss came through the checkpoint
    again.log_loss("rl", torch.tensor(float("nan")), 3, 0.1, c, "run")
    assert again.non_finite_loss() is not None
    with pytest.raises(RunFailure, match="the rl loss became nan at gradient step 4"):
        again.log_loss("rl", torch.tensor(1.0), 4, 0.1, c, "r")


def test_train_returns_leave_out_the_evaluations():
    r, c = records(), Counters()
    for ret, kind in ((-5.0, "train"), (100.0, "eval"), (-3.0, "train"), (7.0, "train")):
        row = r.episode_row(c, ret, 10, 0.1, False, kind)
        assert (row["seed"], row["kind"], row["reading"]) == (3, kind, "custom")  # --set
        r.add_episode(row)
    assert r.train_returns() == [-5.0, -3.0, 7.0]
    assert r.train_returns(last=2) == [-3.0, 7.0]
