"""From stored rows to per-seed numbers (practicecli/thesis/analysis.py), on hand-made runs
whose answers are worked out by hand."""

from __future__ import annotations

import numpy as np
from test_report import write_run

from practicecli.results import store
from practicecli.specs.profiles import resolve
from practicecli.thesis import analysis


def test_per_seed_scores_of_a_hand_made_maze_run(tmp_path):
    """20 episodes: returns -10 for the first 12, then +10. The 10-episode mean first
    reaches 0 at episode 17 (1-based; episodes 8-17 hold five -10s and five +10s); the
    last 10% (2 episodes) average +10; the AUC is (12 * -10 + 8 * 10) / 20 = -2."""
    s = store.Store(tmp_path / "r")
    s.ensure_writable()
    ret = np.where(np.arange(20) < 12, -10.0, 10.0)
    write_run(s, "maze8", "base", 0, ret, np.full(20, 5), reading="literal", extra=100)
    runs = analysis.load_method_runs(s, resolve("maze8", "base", "paper", None, "literal"))
    assert runs is not None and runs.seeds == [0]
    scores = analysis.per_seed_scores(runs, 0.0)
    assert scores["time"].tolist() == [17.0]
    assert scores["final"].tolist() == [10.0]
    assert scores["auc"].tolist() == [-2.0]
    assert scores["steps"].tolist() == [100.0]  # 20 episodes of 5 moves
    assert scores["interactions"].tolist() == [200.0]  # plus 100 practice collection steps


def test_a_seed_that_never_reaches_the_threshold_has_an_infinite_time(tmp_path):
    s = store.Store(tmp_path / "r")
    s.ensure_writable()
    write_run(s, "maze8", "base", 0, np.full(30, -1.0), np.full(30, 5), reading="literal")
    # one lucky first episode must not count: the window needs 10 episodes
    write_run(s, "maze8", "base", 1, [50.0] + [-10.0] * 29, np.full(30, 5), reading="literal")
    runs = analysis.load_method_runs(s, resolve("maze8", "base", "paper", None, "literal"))
    assert analysis.per_seed_scores(runs, 0.0)["time"].tolist() == [np.inf, np.inf]


def test_runs_of_another_reading_are_not_loaded(tmp_path):
    s = store.Store(tmp_path / "r")
    s.ensure_writable()
    write_run(s, "maze8", "base", 0, np.zeros(10), np.full(10, 5), reading="literal")
    assert analysis.load_method_runs(s, resolve("maze8", "base", "paper", None, "careful")) is None
