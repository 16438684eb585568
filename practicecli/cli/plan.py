"""What `practice run` is about to do, before it does it: each planned run with its
manifest (read once, here; the runner reads it again under the run's lock), its state
(new, done, resume), what is left of it by the estimate, the plan line, the dry run's
table, and the question a long plan asks first on a terminal."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import typer

from practicecli.cli.common import PlainTable, err, fmt_duration, out
from practicecli.errors import non_negative_float
from practicecli.results import store
from practicecli.run import costs
from practicecli.run.costs import worker_efficiency
from practicecli.specs.config import PROFILES, RunSpec
from practicecli.specs.methods import build_schedule, size
from practicecli.thesis import experiments

# On a terminal, `practice run` asks before a plan estimated over this many hours
# (PRACTICE_CONFIRM_OVER_H sets another; off a terminal it never asks).
CONFIRM_OVER_H_DEFAULT = 12.0
CONFIRM_ENV = "PRACTICE_CONFIRM_OVER_H"


def runs_word(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


@dataclass(frozen=True)
class Planned:
    """One run of a plan and what the store says of it now."""

    spec: RunSpec
    seed: int
    manifest: store.Manifest | None
    table: dict[str, Any]  # the rates the estimate multiplies by (``costs.rates``)

    @property
    def state(self) -> str:
        """new, done or resume (anything else with a manifest)."""
        m = self.manifest
        return "new" if m is None else ("done" if m.is_done else "resume")

    def left_seconds(self) -> float | None:
        """The estimated cost of what is left: nothing if done, all of it if new, from
        its saved position if it resumes."""
        m = self.manifest
        if m is None:
            return costs.estimate_seconds(self.spec, table=self.table)
        if m.is_done:
            return 0.0
        c = m.counters
        return costs.estimate_seconds(self.spec, c.phase, c.phase_progress, self.table)


class Plan:
    """The runs of one `practice run`, each manifest read once; estimated at the rates
    of ``costs.rates(results)``: an uncalibrated machine's estimates come from the
    finished runs of the store that ran on this CPU where it has some."""

    def __init__(
        self,
        runs: Sequence[tuple[RunSpec, int]],
        results: store.Store,
        table: dict[str, Any] | None = None,
    ) -> None:
        have = results.runs.is_dir()
        self.results = results
        self.table = rates = costs.rates(results) if table is None else table
        self.runs = [
            Planned(spec, seed, results.run_dir(spec, seed).manifest() if have else None, rates)
            for spec, seed in runs
        ]

    def __len__(self) -> int:
        return len(self.runs)

    def words(self) -> str:
        """Which rates the estimates rest on, in words."""
        return costs.rates_words(self.results)

    def todo(self) -> list[RunSpec]:
        return [r.spec for r in self.runs if r.state != "done"]

    def wall(self, workers: int) -> tuple[int, int, float]:
        """(runs to do, of them resumed, estimated wall seconds with ``workers`` at once)."""
        ests = [r.left_seconds() or 0.0 for r in self.runs if r.state != "done"]
        total = sum(ests)
        wall = total / (workers * worker_efficiency(self.table)) if workers > 1 else total
        return len(ests), sum(r.state == "resume" for r in self.runs), wall

    def line(self, workers: int, profile: str) -> str:
        """The first line of `practice run`: how much it is about to do."""
        todo, resume, wall = self.wall(workers)
        return (
            f"{runs_word(len(self))} at profile {profile}: {todo} to do ({resume} from a "
            f"checkpoint), {len(self) - todo} done; estimated {fmt_duration(wall)} with "
            f"{workers} at once {self.words()} (`--dry-run` shows the plan)"
        )

    def print(self, workers: int, figs: dict[str, list[str]]) -> None:
        """The dry run: a row per run (its figures, state, what is left) and the total."""
        table = PlainTable(title="Plan (dry run)")
        for col in ("figure", "run", "seed", "config", "state", "est. time"):
            table.add_column(col)
        total = 0.0
        for r in self.runs:
            m, spec = r.manifest, r.spec
            state = r.state.replace("done", "skip (done)")
            if state == "resume" and m is not None:  # where it resumes; est. is what is left
                phase, done = m.counters.phase, m.counters.phase_progress
                schedule = build_schedule(spec)
                if phase < len(schedule):
                    total_units, unit = size(schedule[phase])
                    state += f" (phase {phase + 1}/{len(schedule)}, {done}/{total_units} {unit})"
            est = r.left_seconds()
            total += est or 0.0
            table.add_row(
                ", ".join(figs.get(spec.config_hash, [])),
                f"{spec.env.id}/{spec.arm}",
                str(r.seed),
                spec.config_hash,
                state,
                fmt_duration(est),
            )
        out.print(table)
        line = f"{runs_word(len(self))}, estimated {fmt_duration(total)} one after another"
        line += f" {self.words()}"
        if workers > 1:
            wall = total / (workers * worker_efficiency(self.table))
            line += f"; {workers} at once (--workers): about {fmt_duration(wall)}"
        out.print(line)

    def confirm(
        self,
        workers: int,
        profile: str,
        figs: dict[str, list[str]],
        reading: Any,
        again: tuple[Any, ...],
    ) -> None:
        """On a terminal, a plan estimated over the threshold asks before anything is
        written, naming the cheaper profiles and what they would cost; "no" exits 0."""
        over = confirm_over_s()  # a bad PRACTICE_CONFIRM_OVER_H is an error anywhere
        if not (sys.stdin.isatty() and err.is_terminal):
            return  # off a terminal the plan line is printed and it starts (README)
        _, _, wall = self.wall(workers)
        if wall <= over:
            return
        targets, overrides, seeds, methods, envs = again
        cheaper = []
        for p in PROFILES:
            if p == profile:
                continue
            other = experiments.plan_runs(targets, p, overrides, seeds, methods, envs, reading)
            cost = Plan(other, self.results, self.table).wall(workers)[2]
            if cost < wall:
                cheaper.append(f"--profile {p} about {fmt_duration(cost)}")
        named = ", ".join(dict.fromkeys(f for ids in figs.values() for f in ids))
        err.print(self.line(workers, profile), markup=False, soft_wrap=True)
        alt = f"; cheaper: {', '.join(cheaper)}" if cheaper else ""
        question = (
            f"{named} at profile {profile} is estimated at {fmt_duration(wall)}{alt}. "
            "Start it? (--yes skips this question)"
        )
        if not typer.confirm(question, default=False, err=True):
            err.print("not started; nothing was written", markup=False)
            raise typer.Exit(0)


def confirm_over_s() -> float:
    """The estimate above which `practice run` asks first on a terminal (seconds)."""
    text = os.environ.get(CONFIRM_ENV)
    if text is None:
        return CONFIRM_OVER_H_DEFAULT * 3600
    return non_negative_float(CONFIRM_ENV, text, "a number of hours >= 0, e.g. 12") * 3600
