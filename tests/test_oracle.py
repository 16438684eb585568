"""The oracle: the optimal policy under a reading's ε and move cap, its expected curve and
one run's first passage."""

from __future__ import annotations

import numpy as np
import torch

from practicecli.thesis import oracle
from practicecli.thesis.oracle import first_threshold_episode

CPU = torch.device("cpu")


def test_oracle_first_passage_is_per_run_and_can_come_before_the_expectation_crosses():
    """Columns are runs. +5 throughout reaches 0 with the first full window, episode 10;
    -10 x 10 then +10 at episode 15 (5 x -10 + 5 x 10 = 0); -1 throughout never."""
    runs = np.zeros((30, 3))
    runs[:, 0] = 5.0
    runs[:, 1] = [-10.0] * 10 + [10.0] * 20
    runs[:, 2] = -1.0
    assert oracle.first_passage(runs, 0.0).tolist() == [10.0, 15.0, np.inf]
    assert oracle.first_passage(runs[:6], 0.0).tolist() == [np.inf] * 3  # no full window
    # Two runs: a = -10 x 10, +30 x 10, +10 x 10; b = -10 x 20, +10 x 10. a's window
    # ending at 13 holds 7 x -10 and 3 x +30 (+20): 13. b's ending at 25 holds 5 x -10
    # and 5 x +10 (0): 25. Their mean is -10 x 10 then +10, which crosses at 15: one run
    # can cross before the expectation does.
    a = np.array([-10.0] * 10 + [30.0] * 10 + [10.0] * 10)
    b = np.array([-10.0] * 20 + [10.0] * 10)
    noisy = np.stack([a, b], axis=1)
    assert oracle.first_passage(noisy, 0.0).tolist() == [13.0, 25.0]
    assert first_threshold_episode(noisy.mean(axis=1), 0.0) == 15
    # median, 2.5% and 97.5% as sample values; never counts as later than any episode
    assert oracle.passage_summary(np.array([10.0, 15.0, np.inf])) == (15.0, 10.0, np.inf)
    assert oracle.describe_passage((119.0, 101.0, 136.0)) == (
        "a median of 119 episodes [95% of runs: 101-136]"
    )
