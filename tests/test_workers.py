"""What the executors share (practicecli/run/workers.py): how many runs go at once and
with how many torch threads. Fast: no process is started."""

from __future__ import annotations


def test_auto_workers_one_per_core_for_maze_plans_and_never_more_than_the_runs(monkeypatch):
    from practicecli.run import workers
    from practicecli.specs.profiles import resolve

    maze = resolve("maze8", "base", "smoke")
    atari = resolve("breakout", "base", "smoke")
    monkeypatch.setattr(workers, "cores", lambda: 8)
    monkeypatch.setattr(workers, "available_memory", lambda: 1 << 40)  # memory no limit
    assert workers.auto_workers("cpu", [maze] * 5) == 5
    assert workers.auto_workers("cpu", [maze] * 20) == 8
    assert workers.auto_workers("cpu", [maze] * 19 + [atari]) == 2  # one per 4 cores
    assert workers.auto_workers("cpu", [maze]) == 1  # a lone run: in this process
    monkeypatch.setattr(workers, "cores", lambda: 2)
    assert workers.auto_workers("cpu", [maze] * 10) == 2
    assert workers.auto_workers("cpu", [atari] * 10) == 1
    opts = workers.Options(workers=2)
    assert workers.threads_per_run(opts) == 1
    # memory: maze8 one-step needs 2 * 19,200 * 11,000 + 20 * 39,321,600 + 1.5 GiB
    one_step = resolve("maze8", "one-step", "paper")
    assert workers.maze_run_bytes(one_step) == 422_400_000 + 786_432_000 + 1_610_612_736
    monkeypatch.setattr(workers, "cores", lambda: 8)
    monkeypatch.setattr(workers, "available_memory", lambda: 8 << 30)  # 8 GiB: 3 fit
    assert workers.auto_workers("cpu", [one_step] * 5) == 3
    monkeypatch.setattr(workers, "available_memory", lambda: 1 << 30)  # never below 1
    assert workers.auto_workers("cpu", [one_step] * 5) == 1
