"""The `practice` command line: a thin layer over experiments, executors, figures,
analysis and report. Each command only parses, calls and renders; ``common`` holds what
they share (the app, the consoles, the option types, and ``handle``, the one place a
PracticeError becomes one line on stderr and its exit code: 2 usage, 1 runtime).

- ``run``: list, show, run
- ``status``: status
- ``results``: readings, oracle, plot
- ``verdicts``: compare, aggregate, report
- ``bank``: export (a store, or TensorBoard scalars), import
- ``bench``: bench replay, practice, throughput, update, memory, calibrate

May import: every layer below it (the top of the package).
"""

from practicecli.cli.common import app, main

# Each module adds its commands, in this order in `practice --help`.
# isort: off
from practicecli.cli import run  # noqa: F401
from practicecli.cli import status  # noqa: F401
from practicecli.cli import results  # noqa: F401
from practicecli.cli import verdicts  # noqa: F401
from practicecli.cli import bank  # noqa: F401
from practicecli.cli import bench  # noqa: F401
# isort: on

__all__ = ["app", "main"]
