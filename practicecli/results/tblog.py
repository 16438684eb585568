"""TensorBoard scalars: written live while a run trains (``practice run --tensorboard
DIR``) or afterwards from a finished store (``practice export tensorboard``).

One TensorBoard run per practicecli run, in ``DIR/<env>-<method>-<reading>-<profile>-seed<N>``
(a ``custom`` reading adds its content hash). Both ways write the same scalars from the
same rows, so a live log and an export of the finished store agree:

=========================  ===============================  ==========================
tag                        value                            step
=========================  ===============================  ==========================
``train/return``           an RL episode's return           RL episode
``train/return_mean10``    mean of the last 10 returns      RL episode (from the 10th)
``train/epsilon``          ε of the episode                 RL episode
``eval/return``            a greedy evaluation's return     RL episode it followed
``loss/td``                TD loss, 100-update mean         RL gradient step
``loss/practice``          practice loss, 100-update mean   practice gradient step
``perf/env_steps_per_s``   env steps per second             RL episode
=========================  ===============================  ==========================

``perf/env_steps_per_s`` is measured live between episode ends; an export (the rows keep
no clock) writes one point, the run's RL steps over its training wall time, at its last
episode. TensorBoard is an optional extra: ``pip install 'practicecli[tensorboard]'``.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from practicecli.errors import UsageError
from practicecli.results import store
from practicecli.specs.config import RunSpec

EXTRA = "pip install 'practicecli[tensorboard]'"
MEAN_WINDOW = 10  # the thesis's maze threshold window (analysis.MAZE_THRESHOLD_WINDOW)
EVENTS_GLOB = "events.out.tfevents.*"


def writer_class(flag: str = "--tensorboard") -> Any:
    """torch's SummaryWriter, or a usage error naming the extra."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise UsageError(f"{flag}: TensorBoard is not installed ({EXTRA})") from None
    return SummaryWriter


def run_name(env: str, method: str, reading: str, profile: str, seed: int, config_hash: str) -> str:
    label = reading if reading != "custom" else f"custom.{config_hash}"
    return f"{env}-{method}-{label}-{profile}-seed{seed}"


def name_of(spec: RunSpec, seed: int) -> str:
    return run_name(spec.env.id, spec.arm, spec.reading, spec.profile, seed, spec.config_hash)


def has_events(directory: Path) -> bool:
    return directory.is_dir() and any(directory.glob(EVENTS_GLOB))


class RunScalars:
    """One run's scalars, fed rows as the engine makes them."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self.fresh = not has_events(directory)  # nothing logged here before
        self._writer = writer_class()(log_dir=str(directory), flush_secs=10)
        self._recent: deque[float] = deque(maxlen=MEAN_WINDOW)
        self._clock: tuple[float, int] | None = None  # (time, env step) of the last episode

    def catch_up(self, rows: Iterable[dict[str, Any]], steps: Iterable[dict[str, Any]]) -> None:
        """A resumed run: the rows it had already made, written if this directory is new
        (else only the 10-episode window is refilled)."""
        for row in rows:
            if self.fresh:
                self.episode(row, timed=False)
            elif row.get("kind", "train") == "train":
                self._recent.append(float(row["return"]))
        if self.fresh:
            for s in steps:
                self.loss(s)

    def episode(self, row: dict[str, Any], timed: bool = True) -> None:
        w, ep, ret = self._writer, int(row["episode"]), float(row["return"])
        if row.get("kind", "train") == "eval":
            w.add_scalar("eval/return", ret, ep)
            return
        w.add_scalar("train/return", ret, ep)
        w.add_scalar("train/epsilon", float(row["epsilon"]), ep)
        self._recent.append(ret)
        if len(self._recent) == MEAN_WINDOW:
            w.add_scalar("train/return_mean10", float(np.mean(self._recent)), ep)
        now, step = time.monotonic(), int(row["env_step"])
        if timed and self._clock is not None and now > self._clock[0]:
            rate = (step - self._clock[1]) / (now - self._clock[0])
            w.add_scalar("perf/env_steps_per_s", rate, ep)
        self._clock = (now, step)

    def loss(self, row: dict[str, Any]) -> None:
        tag = "loss/td" if row["kind"] == "rl" else "loss/practice"
        self._writer.add_scalar(tag, float(row["loss"]), int(row["grad_step"]))

    def rate(self, value: float, episode: int) -> None:
        self._writer.add_scalar("perf/env_steps_per_s", value, episode)

    def flush(self) -> None:
        self._writer.flush()

    def close(self) -> None:
        self._writer.close()


def export(results: store.Store, to: Path) -> list[tuple[str, str]]:
    """Every run of the store into ``to``: (name, what happened) per run. A directory
    that already holds events is left alone (``skipped``), so nothing is written twice."""
    writer_class("export tensorboard")
    out = []
    for m in sorted(results.manifests(), key=lambda m: m.run_id):
        run_dir = store.RunDir(m.dir or results.runs / m.run_id)
        name = run_name(m.env, m.method, m.reading, m.profile, m.seed, m.config_hash)
        target = to / name
        if has_events(target):
            out.append((name, "skipped (events already there)"))
            continue
        rows, steps = run_dir.episodes(), run_dir.steps()
        scalars = RunScalars(target)
        try:
            for row in rows.to_dict("records"):
                scalars.episode(row, timed=False)
            for s in steps.to_dict("records"):
                scalars.loss(s)
            train = rows[rows["kind"] == "train"] if "kind" in rows else rows
            wall = float(m.counters.phase_wall_s.get("train", 0))
            if len(train) and wall > 0:
                scalars.rate(float(train["env_step"].max()) / wall, int(train["episode"].max()))
        finally:
            scalars.close()
        out.append((name, f"{len(rows)} episodes, {len(steps)} loss points ({m.status})"))
    return out
