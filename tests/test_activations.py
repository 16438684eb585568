"""The activation figures' dead-filter counts (practicecli/look/activations.py over
thesis/similarity.py): each stage's dead conv-3 and conv-2 filters on hand-made torsos,
and the sidecar's table of them."""

from __future__ import annotations

import dataclasses

import numpy as np

from practicecli.thesis import similarity


def test_dead_filters_are_counted_stage_by_stage_and_tabled():
    """Practice can kill filters that the transfer hands to the Q network: each stage's
    dead conv-3 and conv-2 filters are counted over the states. Hand-made torsos: every
    weight 0.01 and bias 0.1 on positive inputs keeps every filter alive; a bias of -1000
    kills that filter (ReLU of a negative everywhere), and only that one."""
    import torch

    from practicecli.agent.networks import Torso
    from practicecli.look.activations import dead_table

    def torso(dead3: int, dead2: int) -> dict:
        t = Torso(3, 36, 36)  # conv-3 maps of 1x1
        with torch.no_grad():
            for p in t.parameters():
                p.fill_(0.01 if p.ndim > 1 else 0.1)
            t.conv3.bias[:dead3] = -1000.0
            t.conv2.bias[:dead2] = -1000.0
        return t.state_dict()

    x = torch.rand(5, 3, 36, 36)
    snaps = {"after_initial_practice": {"practice": torso(5, 3)}, "final": {"q": torso(2, 0)}}
    got = similarity.dead_counts(similarity.DEAD_STAGES, snaps, x, 0)
    # no "initial" snapshot (a run banked before they were kept): that stage is left out
    assert got == {"after practice": {"conv3": 5, "conv2": 3},
                   "Q network after RL": {"conv3": 2, "conv2": 0}}  # fmt: skip
    s0 = similarity.SeedSimilarity(0, np.zeros(64), {}, {}, np.zeros(0), np.zeros(0),
                                   dead_at=got)  # fmt: skip
    s1 = dataclasses.replace(s0, seed=1, dead_at={"after practice": {"conv3": 64, "conv2": 1}})
    table = dead_table(similarity.Pooled([s0, s1]), 5)
    assert table[0] == "Dead filters (all zeros over the 5 states), conv-3 / conv-2, of 64 each:"
    assert table[2].splitlines() == [
        "| seed | after practice | Q network after RL |",
        "| --- | --- | --- |",
        "| 0 | 5 / 3 | 2 / 0 |",
        "| 1 | 64 / 1 | - |",
    ]
    assert dead_table(similarity.Pooled([dataclasses.replace(s0, dead_at={})]), 5) == []
