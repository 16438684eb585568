"""The checkpoint: one typed ``RunState``, its layout on disk, and the file protocol."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from practicecli.agent.plain import as_tensors
from practicecli.results.rows import Counters
from practicecli.results.store import Store
from practicecli.run import checkpoints
from practicecli.run.engine import Engine
from practicecli.specs.methods import Collect
from practicecli.specs.profiles import resolve

CPU = torch.device("cpu")

# The top-level keys of a checkpoint as every version so far wrote them (one-step maze8
# smoke during collection: the practice network and memory are still to be used).
LAYOUT = {
    "q_net", "rl_opt", "frozen", "frozen_networks", "replay", "rng", "practice_net",
    "practice_opt", "practice_memory", "rows", "step_rows", "loss_acc", "sessions",
    "run_id", "config_hash", "counters", "arithmetic", "env_state", "episode",
}  # fmt: skip
RNG = {"act", "replay", "practice", "torch", "python", "env", "env_seeded"}


@pytest.fixture
def collecting(tmp_path):
    """A one-step engine 30 transitions into its collection (mid-episode)."""
    spec = resolve("maze8", "one-step", "smoke")
    s = Store(tmp_path / "s")
    s.ensure_writable()
    eng = Engine(spec, 0, s.run_dir(spec, 0), CPU)
    eng._collect(Collect(30))
    return eng


def test_the_state_keeps_the_layout_on_disk_and_comes_back_whole(collecting):
    eng = collecting
    eng.counters.practice_updates, eng.counters.phase_wall_s = 3, {"collect": 1.5}
    eng.records.rows.append({"episode": 0, "return": -20.0})
    payload = eng.state().to_payload()
    assert set(payload) == LAYOUT and set(payload["rng"]) == RNG
    assert payload["counters"]["practice_updates"] == 3  # plain values, not a dataclass
    run = eng.files
    checkpoints.write(run, as_tensors(payload), 1)
    back, why = checkpoints.load(run.checkpoint, eng.spec.config_hash)
    assert why is None and back is not None
    spent = back.counters.phase_wall_s  # the state charges the phase up to now
    assert set(spent) == {"collect"} and 1.5 <= spent["collect"] < 61.5
    assert back.counters == Counters(
        env_interactions=30, practice_updates=3, phase_progress=30, phase_wall_s=spent,
        wall_s=back.counters.wall_s,
    )  # fmt: skip
    assert back.records.rows == [{"episode": 0, "return": -20.0}]
    assert back.env_seeded and back.env_state is not None
    assert back.run_id == run.name and not back.learner["frozen"]
    assert set(back.learner) == LAYOUT - {
        "rows", "step_rows", "loss_acc", "sessions", "run_id", "config_hash", "counters",
        "arithmetic", "env_state", "episode",
    }  # fmt: skip
    assert "env" not in back.learner["rng"]  # the environment's draws are the run's own


def test_a_checkpoint_of_another_configuration_or_an_incomplete_one_is_not_used(collecting):
    eng, run = collecting, collecting.files
    payload = as_tensors(eng.state().to_payload())
    checkpoints.write(run, payload, 1)
    assert checkpoints.load(run.checkpoint, "another") == (
        None, "it belongs to another configuration",
    )  # fmt: skip
    del payload["counters"]
    checkpoints.write(run, payload, 2)
    state, why = checkpoints.load(run.checkpoint, eng.spec.config_hash)
    assert state is None and why == "it lacks part of a run's state (KeyError: 'counters')"
    assert checkpoints.load(run.path / "none.pt", "x") == (None, None)


def test_an_older_payload_reads_with_what_its_version_meant():
    """Written before sessions, the arithmetic, the frozen networks' names, a counter
    and the python draws were kept: each reads as that version meant it."""
    old = {
        "q_net": {}, "rl_opt": {}, "frozen": ["conv1"], "replay": {},
        "rng": {"act": {}, "replay": {}, "practice": {}, "torch": torch.zeros(1),
                "env": {"state": 7}, "env_seeded": 1},
        "rows": [], "step_rows": [], "loss_acc": {"rl": (2.0, 1)},
        "run_id": "r", "config_hash": "h", "counters": {"env_step": 5, "episode": 1},
        "episode": {"obs": np.zeros((2, 2)), "return": -3, "length": 4},
    }  # fmt: skip
    s = checkpoints.RunState.from_payload(old)
    assert s.records.sessions == [] and s.arithmetic is None and s.env_state is None
    assert s.learner["frozen_networks"] == ("q", "practice")  # a freeze covered both
    assert s.counters == Counters(env_step=5, episode=1)  # the rest at their start
    assert s.env_rng == {"state": 7} and s.env_seeded is True
    assert (s.episode.return_, s.episode.length) == (-3.0, 4)
    assert s.records.loss_acc == {"rl": (2.0, 1)}
