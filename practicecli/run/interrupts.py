"""Ctrl-C and SIGTERM during a run: checkpoint at the next step, then exit 130 / 143.

Inside ``deferred()`` the first SIGINT or SIGTERM only records itself; the engine
looks at ``pending()`` after every env step and gradient step, writes a checkpoint
and raises ``Interrupted``. A second signal stops at once (KeyboardInterrupt); the
checkpoint being written is then discarded and the previous complete one is kept.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

_pending: int | None = None
HANDLED = (signal.SIGINT, signal.SIGTERM)


def pending() -> int | None:
    """The signal received since ``deferred()`` began, if any."""
    return _pending


def _record(signum: int, frame: FrameType | None) -> None:
    global _pending
    if _pending is not None:  # asked twice: stop now
        raise KeyboardInterrupt
    _pending = signum


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Record SIGINT/SIGTERM instead of dying (main thread only; elsewhere a no-op)."""
    global _pending
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in HANDLED}
    _pending = None
    for s in HANDLED:
        signal.signal(s, _record)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _pending = None


def name(signum: int) -> str:
    return signal.Signals(signum).name
