"""Ctrl-C and SIGTERM during a run are recorded, not fatal, until the next safe point."""

from __future__ import annotations

import os
import signal

import pytest

from practicecli.run import interrupts


def test_a_signal_inside_deferred_is_recorded_and_a_second_one_stops_at_once():
    with interrupts.deferred():
        assert interrupts.pending() is None
        os.kill(os.getpid(), signal.SIGTERM)
        assert interrupts.pending() == signal.SIGTERM
        assert interrupts.name(interrupts.pending()) == "SIGTERM"
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert interrupts.pending() is None  # cleared, and the old handlers are back
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
