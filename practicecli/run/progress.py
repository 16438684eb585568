"""Progress reporting: what the engine tells the outside world, and both ends of the
worker-event protocol.

The engine calls a ``Reporter``. In the driver that is a ``RichReporter`` (bars on a
terminal) or a ``PlainReporter`` (lines, when the output is a pipe or a log). In a
worker process it is a ``QueueReporter``, which turns each call into an event
``(label, kind, payload)`` on a queue; the driver hands each event to ``deliver``, which
calls the same method on the run's reporter there.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Protocol

from rich.console import Console
from rich.progress import Progress, TaskID


class Reporter(Protocol):
    """What the engine tells the outside world (the CLI draws progress bars)."""

    def phase_started(
        self, index: int, count: int, name: str, total: int, unit: str, done: int = 0
    ) -> None: ...

    def advance(self, amount: int = 1) -> None: ...

    def episode_done(self, row: dict[str, Any]) -> None: ...

    def note(self, message: str) -> None: ...


class NullReporter:
    def phase_started(
        self, index: int, count: int, name: str, total: int, unit: str, done: int = 0
    ) -> None:
        pass

    def advance(self, amount: int = 1) -> None:
        pass

    def episode_done(self, row: dict[str, Any]) -> None:
        pass

    def note(self, message: str) -> None:
        print(message, file=sys.stderr)


class QueueReporter:
    """The engine's reporter inside a worker: events to the driver, progress batched."""

    def __init__(self, queue: Any, label: str) -> None:
        self.queue, self.label = queue, label
        self._pending = 0
        self._episode: dict[str, Any] | None = None  # the latest episode not yet sent
        self._sent = time.monotonic()

    def _put(self, kind: str, payload: Any) -> None:
        self.queue.put((self.label, kind, payload))

    def phase_started(
        self, index: int, count: int, name: str, total: int, unit: str, done: int = 0
    ) -> None:
        self._flush()
        self._put("phase", (index, count, name, total, unit, done))

    def advance(self, amount: int = 1) -> None:
        self._pending += amount
        if time.monotonic() - self._sent > 0.5:
            self._flush()

    def _flush(self) -> None:
        if self._pending:
            self._put("advance", self._pending)
            self._pending = 0
        if self._episode is not None:
            self._put("episode", self._episode)
            self._episode = None
        self._sent = time.monotonic()

    def episode_done(self, row: dict[str, Any]) -> None:
        """The latest episode goes with the next batch of progress (twice a second at
        most), so the driver's label follows every episode without an event for each."""
        self._episode = {"episode": row["episode"], "return": row["return"]}
        if time.monotonic() - self._sent > 0.5:
            self._flush()

    def note(self, message: str) -> None:
        self._put("note", message)


def deliver(reporter: Reporter, kind: str, payload: Any) -> None:
    """The driver's end of the protocol: one worker event to the run's reporter."""
    if kind == "phase":
        reporter.phase_started(*payload)
    elif kind == "advance":
        reporter.advance(payload)
    elif kind == "episode":
        reporter.episode_done(payload)
    else:
        reporter.note(payload)


def fmt_duration(seconds: float | None) -> str:
    if seconds is None:
        return "-"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class RichReporter:
    """Progress bars for the engine: the run, its phase, and the episode returns."""

    def __init__(self, progress: Progress, overall: TaskID, label: str) -> None:
        self.progress = progress
        self.overall = overall
        self.label = label
        self.task: TaskID | None = None
        self.last_return = ""
        self.desc = label

    def phase_started(
        self, index: int, count: int, name: str, total: int, unit: str, done: int = 0
    ) -> None:
        if self.task is not None:
            self.progress.remove_task(self.task)
        self.desc = desc = f"{self.label} [{index + 1}/{count}] {name}"
        self.task = self.progress.add_task(desc, total=max(total, 1) if total else 1)
        self.progress.update(self.task, completed=done if total else 1)

    def advance(self, amount: int = 1) -> None:
        if self.task is not None:
            self.progress.advance(self.task, amount)

    def episode_done(self, row: dict[str, Any]) -> None:
        """Every episode: the phase, then the episode and its return."""
        if self.task is not None:
            self.progress.update(
                self.task,
                description=f"{self.desc} · ep {row['episode']} return {row['return']:.0f}",
            )

    def note(self, message: str) -> None:
        self.progress.console.print(message, markup=False, highlight=False, soft_wrap=True)

    def close(self) -> None:
        if self.task is not None:
            self.progress.remove_task(self.task)
            self.task = None


class PlainReporter:
    """Progress as plain lines, for output that is not a terminal (a pipe, `nohup`, a CI
    log), where rich draws no bars: a line when a phase starts, then one every
    ``interval_s`` seconds: run, phase, position, rate and ETA of the phase."""

    def __init__(self, console: Console, label: str, interval_s: float = 30.0) -> None:
        self.console, self.label, self.interval_s = console, label, interval_s
        self.phase, self.unit, self.total, self.done, self.start_done = "", "", 0, 0, 0
        self.t0 = self.last = time.monotonic()
        self.last_return: float | None = None

    def _line(self, start: bool = False) -> None:
        """At a phase's start its position only (no rate is measured yet); later the
        rate since the start and the ETA; at its end the rate and the time it took."""
        self.last = time.monotonic()
        text = f"{self.label} {self.phase}"
        if self.total:
            spent = self.last - self.t0
            rate = (self.done - self.start_done) / spent if spent > 0 else 0.0
            text += f": {self.done}/{self.total} {self.unit}"
            if self.done >= self.total and not start:
                text += f", {rate:.3g}/s, took {fmt_duration(spent)}"
            elif not start:
                eta = fmt_duration((self.total - self.done) / rate) if rate > 0 else "-"
                text += f", {rate:.3g}/s, ETA {eta}"
        if self.last_return is not None:
            text += f", last return {self.last_return:.0f}"
        self.console.print(text, markup=False, highlight=False, soft_wrap=True)

    def phase_started(
        self, index: int, count: int, name: str, total: int, unit: str, done: int = 0
    ) -> None:
        self.phase = f"[{index + 1}/{count}] {name}"
        self.unit, self.total, self.done, self.start_done = unit, total, done, done
        self.t0 = time.monotonic()
        self._line(start=True)

    def advance(self, amount: int = 1) -> None:
        before, self.done = self.done, self.done + amount
        if self.total and before < self.total <= self.done:
            self._line()  # the phase is complete: its rate and time
        elif time.monotonic() - self.last >= self.interval_s:
            self._line()

    def episode_done(self, row: dict[str, Any]) -> None:
        self.last_return = float(row["return"])

    def note(self, message: str) -> None:
        self.console.print(message, markup=False, highlight=False, soft_wrap=True)

    def close(self) -> None:
        pass
