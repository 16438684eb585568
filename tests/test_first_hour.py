"""Issue 40, a new user's first hour, through the real CLI: on a terminal (a pty) and off
it (a pipe, CliRunner)."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from practicecli.cli import app

runner = CliRunner()


def invoke(*args, env=None):
    return runner.invoke(app, [str(a) for a in args], env=env)


def in_pty(args, cwd, answer=None, prompt=b"Start it?", timeout=120, env=None):
    """Run `python -m practicecli ARGS` with stdin, stdout and stderr on a pseudo
    terminal; type ``answer`` once ``prompt`` shows. (exit code, everything shown)."""
    master, slave = pty.openpty()
    p = subprocess.Popen(
        [sys.executable, "-m", "practicecli", *map(str, args)],
        stdin=slave, stdout=slave, stderr=slave, cwd=cwd, close_fds=True,
        env={**os.environ, "COLUMNS": "200", "NO_COLOR": "1", **(env or {})},
    )  # fmt: skip
    os.close(slave)
    shown, sent, t0 = b"", False, time.monotonic()
    while time.monotonic() - t0 < timeout:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            shown += chunk
        if answer is not None and not sent and prompt in shown:
            os.write(master, answer)
            sent = True
        if not ready and p.poll() is not None:
            break
    p.wait(timeout=30)
    os.close(master)
    return p.returncode, shown.decode(errors="replace").replace("\r\n", "\n")


def test_a_long_plan_asks_first_on_a_terminal_and_no_writes_nothing(tmp_path):
    """Item 2: `practice run fig5.12 --seeds 5` (paper, the default) asks before a plan
    estimated over 12 h, naming the figure and the cheaper profiles with their costs;
    answering no writes nothing and exits 0."""
    rc, shown = in_pty(["run", "fig5.12", "--seeds", 5, "--results-dir", tmp_path / "R"],
                       Path.cwd(), answer=b"n\r")  # fmt: skip
    assert rc == 0, shown
    assert "fig5.12 at profile paper is estimated at" in shown
    assert "cheaper: --profile quick about" in shown and "--profile smoke about" in shown
    assert "not started; nothing was written" in shown
    assert not (tmp_path / "R").exists()


def test_yes_and_off_a_terminal_start_without_asking(tmp_path):
    """Item 2: off a terminal the plan line is printed and it starts; so with --yes on
    one (threshold 0 h here, so that even a tiny smoke run is 'long')."""
    tiny = ["run", "fig5.5", "--method", "base", "--profile", "smoke", "--device", "cpu",
            "--set", "schedule.rl_budget=2"]  # fmt: skip
    r = invoke(*tiny, "--results-dir", tmp_path / "A", env={"PRACTICE_CONFIRM_OVER_H": "0"})
    assert r.exit_code == 0, r.output
    assert "Start it?" not in r.output and "│ done" in r.output
    rc, shown = in_pty([*tiny, "--results-dir", tmp_path / "B", "--yes"], Path.cwd(),
                       env={"PRACTICE_CONFIRM_OVER_H": "0", "PRACTICE_WORKERS": "1"})  # fmt: skip
    assert rc == 0, shown
    assert "Start it?" not in shown and "done" in shown


def test_the_dry_run_names_each_figure_it_plans():
    r = invoke("run", "fig5.12", "fig5.13", "--seeds", 1, "--profile", "quick", "--dry-run")
    assert r.exit_code == 0, r.output
    rows = [ln.split("│")[1:3] for ln in r.output.splitlines() if ln.count("│") > 4]
    by_run = {run.strip(): fig.strip() for fig, run in rows}
    assert by_run["breakout/base"] == "fig5.12, fig5.13"  # one run, drawn by both
    assert by_run["freeway/shared"] == "fig5.13"


@pytest.mark.parametrize("bad", ["-1", "twelve", "nan"])
def test_a_bad_confirmation_threshold_is_one_line(bad):
    rc, shown = in_pty(["run", "fig5.5", "--profile", "smoke"], Path.cwd(),
                       env={"PRACTICE_CONFIRM_OVER_H": bad})  # fmt: skip
    assert rc == 2
    assert f"error: PRACTICE_CONFIRM_OVER_H {bad}: must be a number of hours >= 0" in shown
    assert "Traceback" not in shown
    r = invoke("run", "fig5.5", "--profile", "smoke", env={"PRACTICE_CONFIRM_OVER_H": bad})
    assert r.exit_code == 2 and "PRACTICE_CONFIRM_OVER_H" in r.output
