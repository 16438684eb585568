"""The engine's reporter: piped progress lines and a bar's label."""

from __future__ import annotations

from typer.testing import CliRunner

runner = CliRunner()


def test_piped_progress_lines_say_no_rate_before_one_is_measured_and_end_with_the_time():
    """Item 10: off a terminal a phase's first line gives its position only (it used to
    say "0/s, ETA -"), and its end gives the rate and the time it took."""
    import io

    from rich.console import Console

    from practicecli.run.progress import PlainReporter

    buf = io.StringIO()
    r = PlainReporter(Console(file=buf, width=200), "maze8/base seed 0", interval_s=3600)
    r.phase_started(0, 1, "train 3 episodes", 3, "episodes")
    r.advance()
    r.advance(2)
    first, last = buf.getvalue().splitlines()
    assert first == "maze8/base seed 0 [1/1] train 3 episodes: 0/3 episodes"
    assert last.startswith("maze8/base seed 0 [1/1] train 3 episodes: 3/3 episodes, ")
    assert "/s, took " in last and "ETA" not in last


def test_a_bars_label_follows_every_episode():
    """Item 10: the bar's label shows every episode's return, after its phase (it used to
    change every 5 episodes, replacing the phase); a worker coalesces them in time."""
    import io

    from rich.console import Console
    from rich.progress import Progress

    from practicecli.run.progress import QueueReporter, RichReporter

    bars = Progress(console=Console(file=io.StringIO()))
    overall = bars.add_task("runs", total=1)
    r = RichReporter(bars, overall, "maze8/base seed 0")
    r.phase_started(0, 1, "train 3 episodes", 3, "episodes")
    labels = []
    for episode, ret in ((1, -500.0), (2, -120.0), (3, 14.0)):
        r.episode_done({"episode": episode, "return": ret})
        labels.append(bars.tasks[-1].description)
    assert labels == [
        "maze8/base seed 0 [1/1] train 3 episodes · ep 1 return -500",
        "maze8/base seed 0 [1/1] train 3 episodes · ep 2 return -120",
        "maze8/base seed 0 [1/1] train 3 episodes · ep 3 return 14",
    ]

    class Queue(list):
        put = list.append

    q = Queue()
    w = QueueReporter(q, "run")
    for episode in (1, 2, 3):
        w.episode_done({"episode": episode, "return": float(episode)})
    w.phase_started(1, 2, "practice", 10, "updates")  # flushes: the latest episode first
    assert [e for e in q if e[1] == "episode"] == [
        ("run", "episode", {"episode": 3, "return": 3.0})
    ]
