"""What a run counts and records as it goes: its ``Counters``, one row per episode
(``store.EPISODE_SCHEMA``), one row per logging interval of each loss
(``store.STEP_SCHEMA``), and the same scalars to TensorBoard when asked (``tblog``).
The rows live here until the engine writes them, always from the checkpointed list
(so rows after the last checkpoint roll back on a resume, never duplicate).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from practicecli.errors import Diverged
from practicecli.results import tblog
from practicecli.results.store import Manifest
from practicecli.specs.config import RunSpec
from practicecli.specs.methods import Collect, Practice, build_schedule


@dataclass
class Counters:
    """Everything counted during a run, in its units."""

    env_step: int = 0  # RL env steps
    env_interactions: int = 0  # RL env steps + practice collection env steps
    episode: int = 0  # RL episodes finished
    rl_updates: int = 0  # DQN gradient steps
    practice_updates: int = 0  # practice gradient steps
    phase: int = 0  # index of the current phase in the schedule
    phase_progress: int = 0  # episodes, env steps or gradient steps done in the phase
    wall_s: float = 0.0  # seconds of wall time spent, over all sessions
    phase_wall_s: dict[str, float] = field(default_factory=dict)  # seconds per phase kind
    eval_episodes: int = 0  # greedy evaluation episodes finished
    stopped_early_at: int = -1  # RL env step at which the early-stopping rule fired
    best_mean: float = float("-inf")  # early stopping: best mean of the last 100 returns
    best_mean_step: int = 0  # early stopping: RL env step of that best

    def charge(
        self, schedule: Sequence[Any], now: float, since: float, phase: int | None = None
    ) -> float:
        """Add the run's wall seconds from ``since`` to ``now`` to the kind of ``phase``
        (default: the current one), at the phase's end and at each checkpoint (so a phase
        resumed keeps the seconds of every session, not only its last); returns ``now``,
        the next mark."""
        phase = self.phase if phase is None else phase
        if phase < len(schedule):
            kind = type(schedule[phase]).__name__.lower()
            self.phase_wall_s[kind] = self.phase_wall_s.get(kind, 0.0) + now - since
        return now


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
        self, counters: Any, ret: float, length: int, eps: float, terminated: bool, kind: str
    ) -> dict[str, Any]:
        """One episode row (``store.EPISODE_SCHEMA``) at the engine's counters."""
        c = counters
        return {
            "env": self.spec.env.id,
            "method": self.spec.arm,
            "config_hash": self.spec.config_hash,
            "seed": self.seed,
            "episode": c.episode,
            "env_step": c.env_step,
            "env_interactions": c.env_interactions,
            "return": ret,
            "length": length,
            "epsilon": eps,
            "phase": c.phase,
            "terminated": terminated,
            "reading": self.spec.reading,
            "kind": kind,
        }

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
        self, kind: str, loss: torch.Tensor, grad_step: int, eps: float, counters: Any,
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
        step_row = {
            "kind": kind,
            "phase": counters.phase,
            "env_step": counters.env_step,
            "grad_step": grad_step,
            "loss": mean,
            "epsilon": eps,
        }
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

    def state_dict(self) -> dict[str, Any]:
        return {
            "rows": self.rows,
            "step_rows": self.step_rows,
            "loss_acc": {k: (float(v.item()), self._n[k]) for k, v in self._sum.items()},
            "sessions": self.sessions,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rows = list(state["rows"])
        self.step_rows = list(state["step_rows"])
        for k, (total, n) in state["loss_acc"].items():
            self._sum[k].fill_(total)
            self._n[k] = n
        self.sessions = list(state.get("sessions", []))  # none in older checkpoints

    def open_tensorboard(self, root: Path) -> None:
        """Write scalars live under ``root``, back-filling the rows a resume brought."""
        self.scalars = tblog.RunScalars(root / tblog.name_of(self.spec, self.seed))
        self.scalars.catch_up(self.rows, self.step_rows)

    def close(self) -> None:
        if self.scalars is not None:
            self.scalars.close()
            self.scalars = None


def measured_rates(m: Manifest) -> dict[str, Any]:
    """What a run's own clock says it cost per unit, by phase kind: seconds per RL env
    step (Atari: steps before learning starts count 1/20, as in the estimate), per
    practice gradient step and per collected transition; with the torch threads and
    the CPU it ran on. {} where a run has no phase times."""
    wall = m.counters.get("phase_wall_s") or {}
    if not wall or not m.spec:
        return {}
    spec = m.run_spec()
    phases = build_schedule(spec)
    practice_steps = sum(p.grad_steps for p in phases if isinstance(p, Practice))
    collect_steps = sum(p.transitions for p in phases if isinstance(p, Collect))
    out: dict[str, Any] = {}
    steps = int(m.counters.get("env_step", 0))
    if wall.get("train") and steps:
        atari = spec.schedule.budget_unit != "episodes"
        starts = min(spec.dqn.learning_starts, steps) if atari else 0
        out["seconds_per_env_step"] = round(wall["train"] / (steps - starts + starts / 20), 6)
    if wall.get("practice") and practice_steps:
        out["seconds_per_practice_step"] = round(wall["practice"] / practice_steps, 6)
    if wall.get("collect") and collect_steps:
        out["seconds_per_collect_step"] = round(wall["collect"] / collect_steps, 7)
    if out:
        out["torch_threads"] = m.threads
        out["cpus"] = m.cpus()
    return out
