"""Ctrl-C and SIGTERM during a run are recorded, not fatal, until the next safe point."""

from __future__ import annotations

import os
import signal

import pytest

from practicecli.run import interrupts


def test_a_signal_inside_deferred_is_recorded_and_a_second_one_stops_at_once():
    # what was there before: Python's own handler, or SIG_IGN where the suite was started
    # in the background of a script (`nohup pytest &` ignores SIGINT for its children)
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with interrupts.deferred():
        assert interrupts.pending() is None
        os.kill(os.getpid(), signal.SIGTERM)
        assert interrupts.pending() == signal.SIGTERM
        assert interrupts.name(interrupts.pending()) == "SIGTERM"
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert interrupts.pending() is None  # cleared, and the old handlers are back
    assert {s: signal.getsignal(s) for s in before} == before
