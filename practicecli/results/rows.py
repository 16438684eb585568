"""The typed values a run writes: its ``Counters`` (in the manifest and the checkpoint)
and its two kinds of row, each a dataclass that owns its parquet schema.

An ``EpisodeRow`` is one line of ``episodes.parquet`` and a ``StepRow`` one line of
``_steps.parquet``; each field carries its Arrow type and its meaning, so the columns
are declared where the rows are built and nowhere else. Rows travel as plain records
(``record()``: column name to value), which is what a checkpoint holds (plain values,
nothing unpickled) and what pyarrow writes. ``EpisodeRow.backfill`` reads rows written
before a column existed with that column's old meaning.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import pandas as pd
import pyarrow as pa


def _col(arrow: pa.DataType, doc: str, name: str | None = None) -> Any:
    """A row field: its Arrow type, its meaning, and its column name if not its own."""
    return field(metadata={"arrow": arrow, "doc": doc, "column": name})


def _column(f: dataclasses.Field[Any]) -> str:
    return str(f.metadata["column"] or f.name)


def _schema(cls: type) -> pa.Schema:
    return pa.schema([(_column(f), f.metadata["arrow"]) for f in dataclasses.fields(cls)])


class _Row:
    __slots__ = ()
    SCHEMA: ClassVar[pa.Schema]

    def record(self) -> dict[str, Any]:
        """The row as column name -> value (what the parquet file and a checkpoint hold)."""
        return {_column(f): getattr(self, f.name) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    @classmethod
    def columns(cls) -> list[str]:
        return list(cls.SCHEMA.names)

    @classmethod
    def docs(cls) -> dict[str, str]:
        """Each column's meaning, in column order (for the docs and ``--help``)."""
        return {_column(f): str(f.metadata["doc"]) for f in dataclasses.fields(cls)}  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True)
class EpisodeRow(_Row):
    """One episode of one run: a line of ``episodes.parquet``."""

    env: str = _col(pa.string(), "the environment id (maze8, pong, ...)")
    method: str = _col(pa.string(), "the method or variant (the spec's arm)")
    config_hash: str = _col(pa.string(), "the spec's content hash (specs.config)")
    seed: int = _col(pa.int64(), "the run's seed")
    episode: int = _col(pa.int64(), "RL episode index, from 0")
    env_step: int = _col(pa.int64(), "RL env steps at the end of the episode")
    env_interactions: int = _col(pa.int64(), "RL steps + practice collection steps")
    return_: float = _col(pa.float64(), "undiscounted return of the episode", "return")
    length: int = _col(pa.int64(), "env steps in the episode")
    epsilon: float = _col(pa.float64(), "ε used during the episode (its last step)")
    phase: int = _col(pa.int64(), "index of the schedule phase the episode ended in")
    terminated: bool = _col(pa.bool_(), "reached a terminal state (maze: the goal)")
    reading: str = _col(pa.string(), "the reading of the open settings (`practice readings`)")
    kind: str = _col(pa.string(), "train (ε-greedy, learned from) or eval (greedy, eval.*)")

    # Columns added after the first banked runs, and what rows written before them meant.
    BEFORE: ClassVar[dict[str, str]] = {"reading": "literal", "kind": "train"}

    @classmethod
    def backfill(cls, df: pd.DataFrame) -> pd.DataFrame:
        """Rows written before a column existed, with that column's old meaning."""
        for col, value in cls.BEFORE.items():
            if col not in df.columns:
                df[col] = value
        return df


@dataclass(frozen=True, slots=True)
class StepRow(_Row):
    """The mean of one loss over one logging interval: a line of ``_steps.parquet``."""

    kind: str = _col(pa.string(), '"rl" or "practice"')
    phase: int = _col(pa.int64(), "index of the schedule phase")
    env_step: int = _col(pa.int64(), "RL env steps so far")
    grad_step: int = _col(pa.int64(), "gradient steps of this kind so far")
    loss: float = _col(pa.float64(), "mean loss over the logging interval")
    epsilon: float = _col(pa.float64(), "ε at the interval's end")


EpisodeRow.SCHEMA = _schema(EpisodeRow)
StepRow.SCHEMA = _schema(StepRow)


@dataclass
class Counters:
    """Everything counted during a run, in its units (the manifest's ``counters``, a
    checkpoint's too)."""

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

    @classmethod
    def from_json(cls, obj: dict[str, Any] | None) -> Counters:
        """From a manifest or a checkpoint: a counter written before it existed reads as
        its start value; a key this version does not know is dropped."""
        names = {f.name for f in dataclasses.fields(cls)}
        c = cls(**{k: v for k, v in (obj or {}).items() if k in names})
        c.phase_wall_s = dict(c.phase_wall_s or {})
        return c

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def copy(self) -> Counters:
        """A copy that the run's later counting leaves as it is (for a manifest)."""
        return Counters.from_json(self.to_json())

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
