"""The one domain exception family; ``cli.common.handle`` turns it into a message and an
exit code."""

from __future__ import annotations

import difflib
import errno
from collections.abc import Iterable
from pathlib import Path


class PracticeError(Exception):
    """A failure to report to the user as one line, without a traceback."""

    exit_code = 1


class UsageError(PracticeError):
    """Bad input from the user (a flag, a key, a file): exit code 2."""

    exit_code = 2


class RunFailure(PracticeError):
    """A run or a command failed at run time: exit code 1."""

    exit_code = 1


class Diverged(RunFailure):
    """A loss or the weights stopped being finite. Never checkpointed after; the runner
    says whether an earlier checkpoint is there to resume from (``kept_or_not``)."""

    @staticmethod
    def kept_or_not(checkpoint_exists: bool) -> str:
        if checkpoint_exists:
            return "the last good checkpoint is kept"
        return "no checkpoint had been taken yet: a rerun starts over"


class Interrupted(PracticeError):
    """SIGINT or SIGTERM: a checkpoint was written; exit 128 + the signal (130, 143)."""

    def __init__(self, signum: int, message: str, checkpointed: str = "") -> None:
        super().__init__(message)
        self.signum = signum
        self.exit_code = 128 + signum
        self.checkpointed = checkpointed  # "<run> checkpointed at <where>", if one was

    def __reduce__(self) -> tuple[type, tuple[int, str, str]]:  # across processes (workers)
        return (Interrupted, (self.signum, str(self), self.checkpointed))


def disk_error(exc: OSError, where: Path) -> str:
    """One line for a failed write (a full disk above all)."""
    where = exc.filename or where
    if exc.errno == errno.ENOSPC:
        return (
            f"no space left on device while writing {where}; nothing partial was kept: "
            "free some space and rerun the same command (a run resumes from its last "
            "complete checkpoint)"
        )
    return f"cannot write {where}: {exc.strerror or exc}"


def positive_int(flag: str, text: str, valid: str) -> int:
    """``text`` as a whole number >= 1, or a UsageError naming the flag and the value."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise UsageError(f"{flag} {text}: must be {valid}")
    return n


def non_negative_float(flag: str, text: str, valid: str) -> float:
    """``text`` as a number >= 0, or a UsageError naming the flag and the value."""
    try:
        x = float(text)
    except ValueError:
        x = -1.0
    if not x >= 0:  # also NaN
        raise UsageError(f"{flag} {text}: must be {valid}")
    return x


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """'; did you mean X?' for the closest choice (the standard library's difflib), or ''."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.75)
    return f"; did you mean {close[0]!r}?" if close else ""
