"""What a run records as it goes: one row per episode (``rows.EpisodeRow``), one row per
logging interval of each loss (``rows.StepRow``), at the run's ``rows.Counters``, and
the same scalars to TensorBoard when asked (``tblog``).
The rows live here until the engine writes them, always from the checkpointed list
(so rows after the last checkpoint roll back on a resume, never duplicate).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from practicecli.errors import Diverged
from practicecli.results import tblog
from practicecli.results.rows import Counters, EpisodeRow, StepRow
from practicecli.specs.config import RunSpec


@dataclass
class RecordsState:
    """What a checkpoint keeps of a run's records (``checkpoints.RunState.records``)."""

    rows: list[dict[str, Any]]  # EpisodeRow records
    step_rows: list[dict[str, Any]]  # StepRow records
    loss_acc: dict[str, tuple[float, int]]  # per loss kind: the running sum and its count
    sessions: list[dict[str, Any]] = field(default_factory=list)  # none in older checkpoints


class RunRecords:
    """Episode rows, loss rows and their live TensorBoard copy, for one run."""

    def __init__(self, spec: RunSpec, seed: int, device: torch.device) -> None:
        self.spec, self.seed = spec, seed
        self.rows: list[dict[str, Any]] = []
        self.step_rows: list[dict[str, Any]] = []
        self.scalars: tblog.RunScalars | None = None
        # Losses are summed on the device and read once per logging interval.
        self._sum = {k: torch.zeros((), device=device) for k in ("rl", "practice")}
        self._n = {"rl": 0, "practice": 0}
        # one per process that ran the run: cpu, start time, the run's wall time before it
        self.sessions: list[dict[str, Any]] = []

    def episode_row(
        self, c: Counters, ret: float, length: int, eps: float, terminated: bool, kind: str
    ) -> dict[str, Any]:
        """One episode row (``rows.EpisodeRow``, as its record) at the engine's counters."""
        s = self.spec
        return EpisodeRow(
            env=s.env.id, method=s.arm, config_hash=s.config_hash, seed=self.seed,
            episode=c.episode, env_step=c.env_step, env_interactions=c.env_interactions,
            return_=ret, length=length, epsilon=eps, phase=c.phase, terminated=terminated,
            reading=s.reading, kind=kind,
        ).record()  # fmt: skip

    def add_episode(self, row: dict[str, Any]) -> None:
        self.rows.append(row)
        if self.scalars is not None:
            self.scalars.episode(row)

    def train_returns(self, last: int | None = None) -> list[float]:
        """Returns of the training episodes (not the greedy evaluations), the ``last`` ones."""
        out: list[float] = []
        for r in reversed(self.rows):
            if last is not None and len(out) == last:
                break
            if r.get("kind", "train") == "train":
                out.append(r["return"])
        return out[::-1]

    def log_loss(
        self, kind: str, loss: torch.Tensor, grad_step: int, eps: float, counters: Counters,
        run_name: str,
    ) -> None:  # fmt: skip
        """Add one loss; every ``log_interval`` of them, one step row of their mean."""
        self._sum[kind] += loss.detach().float()
        self._n[kind] += 1
        if self._n[kind] < self.spec.log_interval:
            return
        mean = float(self._sum[kind].item()) / self._n[kind]
        if not np.isfinite(mean):
            raise Diverged(
                f"run {run_name}: the {kind} loss became {mean} at gradient step {grad_step}"
            )
        step_row = StepRow(kind, counters.phase, counters.env_step, grad_step, mean, eps).record()
        self.step_rows.append(step_row)
        if self.scalars is not None:
            self.scalars.loss(step_row)
        self._sum[kind].zero_()
        self._n[kind] = 0

    def non_finite_loss(self) -> tuple[str, float] | None:
        """A loss kind whose running sum is not finite, and that sum."""
        for kind, total in self._sum.items():
            if self._n[kind] and not bool(torch.isfinite(total)):
                return kind, float(total.item())
        return None

    def state(self) -> RecordsState:
        return RecordsState(
            rows=self.rows,
            step_rows=self.step_rows,
            loss_acc={k: (float(v.item()), self._n[k]) for k, v in self._sum.items()},
            sessions=self.sessions,
        )

    def load_state(self, state: RecordsState) -> None:
        self.rows = list(state.rows)
        self.step_rows = list(state.step_rows)
        for k, (total, n) in state.loss_acc.items():
            self._sum[k].fill_(total)
            self._n[k] = n
        self.sessions = list(state.sessions)

    def open_tensorboard(self, root: Path) -> None:
        """Write scalars live under ``root``, back-filling the rows a resume brought."""
        self.scalars = tblog.RunScalars(root / tblog.name_of(self.spec, self.seed))
        self.scalars.catch_up(self.rows, self.step_rows)

    def close(self) -> None:
        if self.scalars is not None:
            self.scalars.close()
            self.scalars = None
