"""What a run was made with: the code's commit, library versions, the time."""

from __future__ import annotations

import functools
import platform
import subprocess
import time
from pathlib import Path


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the code this process runs: read once, at the first manifest a
    process writes (asking again later would name whatever the checkout has moved to
    since, while the process keeps running the code it imported)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def versions() -> dict[str, str]:
    import gymnasium
    import numpy
    import pandas
    import pyarrow
    import torch

    from practicecli import __version__

    return {
        "practicecli": __version__,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": numpy.__version__,
        "gymnasium": gymnasium.__version__,
        "pandas": pandas.__version__,
        "pyarrow": pyarrow.__version__,
        "platform": platform.platform(),
    }


def now() -> str:
    """Local time with its offset, as manifests and locks write it."""
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")
