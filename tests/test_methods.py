from __future__ import annotations

from practicecli.specs.config import CONV, DENSE
from practicecli.specs.methods import Collect, Freeze, Practice, Train, Transfer, build_schedule
from practicecli.specs.profiles import resolve


def schedule(spec):
    """The phases as a list (build_schedule shares one frozen tuple per spec)."""
    phases = build_schedule(spec)
    assert isinstance(phases, tuple) and phases is build_schedule(spec)
    return list(phases)


def _train_total(phases):
    return sum(p.amount for p in phases if isinstance(p, Train))


def test_base_is_one_training_phase():
    assert schedule(resolve("maze8", "base", "paper")) == [Train(300, "episodes")]


def test_one_step_sequence():
    assert schedule(resolve("maze8", "one-step", "paper")) == [
        Collect(10_000),
        Practice(10_000, "practice_memory"),
        Transfer("practice", "q", CONV),
        Train(300, "episodes"),
    ]


def test_iterative_maze_sequence_freezes_conv_and_respects_the_budget():
    phases = schedule(resolve("maze8", "iterative", "paper"))
    assert phases[:4] == [
        Collect(10_000),
        Practice(10_000, "practice_memory"),
        Transfer("practice", "q", CONV),
        Freeze(CONV),
    ]
    one_round = [
        Train(20, "episodes"),
        Transfer("q", "practice", DENSE),
        Practice(1_000, "practice_memory"),
        Transfer("practice", "q", DENSE),
    ]
    # 300 episodes / 20 per round: 15 rounds, the last one without the practice after it
    assert phases[4:8] == one_round
    assert phases[4:] == one_round * 14 + [Train(20, "episodes")]
    assert _train_total(phases) == 300


def test_iterative_atari_nothing_frozen_and_40_round_cap():
    phases = schedule(resolve("breakout", "iterative", "paper"))
    assert not any(isinstance(p, Freeze) for p in phases)
    trains = [p for p in phases if isinstance(p, Train)]
    # 2M steps in rounds of 500k: 4 rounds fit within the cap of 40
    assert trains == [Train(500_000, "env_steps")] * 4
    assert [p for p in phases if isinstance(p, Practice)] == [
        Practice(1_000_000, "practice_memory")
    ] + [Practice(100, "practice_memory")] * 3


def test_shared_starts_with_training_and_practices_from_the_replay():
    phases = schedule(resolve("breakout", "shared", "paper"))
    assert phases[:4] == [
        Train(500_000, "env_steps"),
        Transfer("q", "practice", CONV),
        Practice(250_000, "replay"),
        Transfer("practice", "q", CONV),
    ]
    assert not any(isinstance(p, Collect) for p in phases)
    assert all(p.memory == "replay" for p in phases if isinstance(p, Practice))
    assert _train_total(phases) == 2_000_000


def test_n_iter_cap_leaves_a_final_training_phase():
    spec = resolve("maze8", "iterative", "paper", {"schedule.n_iter": "2"})
    phases = schedule(spec)
    trains = [p.amount for p in phases if isinstance(p, Train)]
    assert trains == [20, 20, 260]
