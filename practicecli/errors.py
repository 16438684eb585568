"""The one domain exception family; ``cli.py`` turns it into a message and an exit code."""

from __future__ import annotations


class PracticeError(Exception):
    """A failure to report to the user as one line, without a traceback."""

    exit_code = 1


class UsageError(PracticeError):
    """Bad input from the user (a flag, a key, a file): exit code 2."""

    exit_code = 2


class RunFailure(PracticeError):
    """A run or a command failed at run time: exit code 1."""

    exit_code = 1
