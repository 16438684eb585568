"""Fault injection for the resume tests: real signals and checkpoints at exact points.

``PRACTICECLI_FAULT`` holds comma-separated ``ACTION@point:count`` items. ``point``
is ``collect`` (transitions collected), ``practice`` (practice updates), ``train``
(RL env steps) or ``checkpoint`` (checkpoints this process has begun). ``ACTION``
is a signal name (``KILL``, ``INT``, ``TERM``: the process sends it to itself when
the point is reached; at ``checkpoint`` halfway through writing the file) or
``CHECKPOINT`` (take a checkpoint there). For example
``CHECKPOINT@train:50,KILL@train:70`` checkpoints at env step 50 and dies by
SIGKILL at 70. Unset, as always outside tests, every hook is one ``is None`` test.
"""

from __future__ import annotations

import os
import signal
from typing import IO, Any


def _parse(text: str | None) -> list[tuple[str, str, int]] | None:
    if not text:
        return None
    out = []
    for item in text.split(","):
        action, _, rest = item.strip().partition("@")
        point, _, count = rest.partition(":")
        out.append((action, point, int(count)))
    return out


_FAULTS = _parse(os.environ.get("PRACTICECLI_FAULT"))


def _signal(action: str) -> int:
    return int(getattr(signal, f"SIG{action}"))


def hit(point: str, count: int) -> bool:
    """Send any signal configured for this point; True if a checkpoint is asked for."""
    if _FAULTS is None:
        return False
    checkpoint = False
    for action, p, n in _FAULTS:
        if p == point and n == count:
            if action == "CHECKPOINT":
                checkpoint = True
            else:
                os.kill(os.getpid(), _signal(action))
    return checkpoint


class _DieHalfway:
    """A file that sends a signal to its own process once ``limit`` bytes are written."""

    def __init__(self, fh: IO[bytes], signum: int, limit: int = 1 << 20) -> None:
        self.fh, self.signum, self.limit, self.written = fh, signum, limit, 0

    def write(self, data: Any) -> int:
        n = self.fh.write(data)
        self.written += n
        if self.written >= self.limit:
            self.fh.flush()
            os.kill(os.getpid(), self.signum)
        return n

    def __getattr__(self, name: str) -> Any:
        return getattr(self.fh, name)


def checkpoint_file(fh: IO[bytes], count: int) -> IO[bytes]:
    """The checkpoint's file handle, or one that dies halfway through writing it."""
    for action, p, n in _FAULTS or []:
        if p == "checkpoint" and n == count and action != "CHECKPOINT":
            return _DieHalfway(fh, _signal(action))  # type: ignore[return-value]
    return fh
