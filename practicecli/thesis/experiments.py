"""Figures and tables as data: each id maps to the runs it needs and how it is drawn.

``run``, ``plot``, ``aggregate``, ``compare`` and ``report`` all start from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from practicecli.envs import registry
from practicecli.errors import UsageError, did_you_mean
from practicecli.specs import readings
from practicecli.specs.config import METHODS, RunSpec
from practicecli.specs.profiles import resolve
from practicecli.specs.readings import Reading
from practicecli.specs.variants import VARIANTS

Kind = Literal["maze_layout", "atari_frame", "reward", "epsilon", "activations", "table"]


@dataclass(frozen=True)
class Panel:
    """One axes of a figure: an environment and the methods drawn on it."""

    env: str
    methods: tuple[str, ...]
    label: str = ""  # "(a)", "(b)" for two-panel figures


@dataclass(frozen=True)
class Figure:
    """A figure or table of Chapters 5-6."""

    id: str
    title: str
    kind: Kind
    panels: tuple[Panel, ...] = ()
    threshold: float | None = None  # the thesis's dotted line
    source: str = ""  # where it is in the thesis
    # reward figures: methods whose convergence levels are drawn dotted (Fig. 5.7)
    convergence_lines: tuple[str, ...] = ()
    # tables: the environments whose runs the table describes (default: its panel's)
    describes: tuple[str, ...] = ()

    def envs(self) -> list[str]:
        """Its panels' environments, in order, without repeats."""
        return list(dict.fromkeys(p.env for p in self.panels))

    def run_keys(self) -> list[tuple[str, str]]:
        """(env, method) pairs, in drawing order, without repeats."""
        keys: list[tuple[str, str]] = []
        for p in self.panels:
            for m in p.methods:
                if (p.env, m) not in keys:
                    keys.append((p.env, m))
        return keys

    def specs(
        self,
        profile: str,
        overrides: dict[str, str] | None = None,
        reading: Reading | str | None = None,
    ) -> list[RunSpec]:
        return [resolve(env, m, profile, overrides, reading) for env, m in self.run_keys()]


# The dotted threshold lines (envs/registry.py says where each comes from).
THRESHOLDS = {e: i.threshold for e, i in registry.ENVS.items()}

BO = ("base", "one-step")
BOI = ("base", "one-step", "iterative")
BOIS = ("base", "one-step", "iterative", "shared")

FIGURES: dict[str, Figure] = {
    f.id: f
    for f in [
        Figure(
            "fig5.1",
            "Visual Maze 8x8 as the agent sees it (16x16 beside it)",
            "maze_layout",
            (Panel("maze8", ()), Panel("maze16", ())),
            source="Section 5.1",
        ),
        Figure(
            "fig5.2", "Atari 2600 Pong", "atari_frame", (Panel("pong", ()),), source="Section 5.1"
        ),
        Figure(
            "fig5.3",
            "Atari 2600 Breakout",
            "atari_frame",
            (Panel("breakout", ()),),
            source="Section 5.1",
        ),
        Figure(
            "fig5.4",
            "Atari 2600 Freeway",
            "atari_frame",
            (Panel("freeway", ()),),
            source="Section 5.1",
        ),
        Figure(
            "fig5.5",
            "Reward per episode, practice with DQN vs base DQN, Visual Maze 8x8",
            "reward",
            (Panel("maze8", BO),),
            threshold=0.0,
            source="Section 5.3.1",
        ),
        Figure(
            "fig5.6",
            "Epsilon used for practice DQN and base DQN",
            "epsilon",
            (Panel("breakout", BO),),
            source="Section 5.3.2",
        ),
        Figure(
            "fig5.7",
            "Mean reward of the last 100 episodes, Breakout",
            "reward",
            (Panel("breakout", BO),),
            source="Section 5.3.2",
            convergence_lines=("base", "one-step"),
        ),
        Figure(
            "fig5.8",
            "Mean reward of the last 100 episodes, Pong",
            "reward",
            (Panel("pong", BO),),
            threshold=THRESHOLDS["pong"],  # claim 2's: "reached the threshold value earlier"
            source="Section 5.3.2",
        ),
        Figure(
            "fig5.9",
            "Mean reward of the last 100 episodes, Freeway",
            "reward",
            (Panel("freeway", BO),),
            threshold=THRESHOLDS["freeway"],  # claim 2's: "reached the threshold value earlier"
            source="Section 5.3.2",
        ),
        Figure(
            "fig5.10",
            "Iterative practice vs practice with DQN vs base DQN, Visual Maze",
            "reward",
            (Panel("maze8", BOI, "(a)"), Panel("maze16", BOI, "(b)")),
            threshold=0.0,
            source="Section 5.4.1",
        ),
        Figure(
            "fig5.11",
            "Epsilon used for iterative practice vs other models",
            "epsilon",
            (Panel("breakout", BOI),),
            source="Section 5.4.2",
        ),
        Figure(
            "fig5.12",
            "Iterative practice vs practice with DQN vs base DQN, Atari",
            "reward",
            (Panel("breakout", BOI, "(a)"), Panel("freeway", BOI, "(b)")),
            source="Section 5.4.2",
        ),
        Figure(
            "fig5.13",
            "Shared experience for iterative practice vs other models, Atari",
            "reward",
            (Panel("breakout", BOIS, "(a)"), Panel("freeway", BOIS, "(b)")),
            source="Section 5.5",
        ),
        Figure(
            "fig6.1",
            "Conv-3 activations after practice and after RL training, maze 8x8",
            "activations",
            (Panel("maze8", ("one-step", "base")),),  # base: the reference (similarity.py)
            source="Section 6.1",
        ),
        Figure(
            "fig6.2",
            "Conv-3 activations after practice and after RL training, Breakout",
            "activations",
            (Panel("breakout", ("one-step", "base")),),
            source="Section 6.1",
        ),
        # The project's own arms (variants.py), not figures of the thesis.
        Figure(
            "arm.locked",
            "Attribution: iterative vs one-step with the conv layers locked, Visual Maze 8x8",
            "reward",
            (Panel("maze8", ("one-step", "one-step-locked", "iterative")),),
            threshold=0.0,
            source="the project's attribution arm (not in the thesis)",
        ),
        Figure(
            "arm.practice4x",
            "Sensitivity: one-step with four times the practice, Breakout",
            "reward",
            (Panel("breakout", ("base", "one-step", "one-step-practice4x")),),
            source="the project's sensitivity arm (not in the thesis)",
        ),
        Figure(
            "table5.1",
            "Hyperparameters for Visual Maze",
            "table",
            (Panel("maze8", BOI),),
            source="Table 5.1",
            describes=("maze8", "maze16"),
        ),
        Figure(
            "table5.2",
            "Hyperparameters for Atari",
            "table",
            (Panel("breakout", BOIS),),
            source="Table 5.2",
        ),
    ]
}

ATARI = registry.games()


def get_figure(fig_id: str) -> Figure:
    if fig_id not in FIGURES:
        hint = did_you_mean(fig_id, FIGURES)
        raise UsageError(f"unknown figure {fig_id!r}{hint} (valid: {', '.join(FIGURES)}, all)")
    return FIGURES[fig_id]


def expand_targets(targets: list[str]) -> list[Figure]:
    """Figure ids (or ``all``) -> figures, in the order of docs/methods.md's table."""
    if not targets:
        raise UsageError(f"give a figure id (valid: {', '.join(FIGURES)}, all)")
    if "all" in targets:
        return list(FIGURES.values())
    out = []
    for t in targets:
        if t in METHODS or t in VARIANTS:  # `--method base one-step`: the second is a target
            raise UsageError(
                f"{t!r} is a method, not a figure: give each method its own --method "
                f"(--method base --method one-step)"
            )
        f = get_figure(t)
        if f not in out:
            out.append(f)
    return out


def file_name(fig: Figure, reading: Reading | str | None) -> str:
    """``fig5.5`` under the default reading, ``fig5.5-literal`` under another."""
    name = readings.get(reading).name
    return fig.id if name == readings.DEFAULT_READING else f"{fig.id}-{name}"


def needs_runs(fig: Figure) -> bool:
    """Tables and environment pictures need no training runs."""
    return fig.kind in ("reward", "epsilon", "activations")


def snapshot_keys() -> set[tuple[str, str]]:
    """The (env, method) pairs whose snapshots a figure reads: the activation figures'
    runs (``practice export --snapshots figures`` banks snapshots of these only)."""
    return {k for fig in FIGURES.values() if fig.kind == "activations" for k in fig.run_keys()}


def plan_runs(
    targets: list[str],
    profile: str,
    overrides: dict[str, str],
    seeds: list[int],
    methods: list[str] | None = None,
    envs: list[str] | None = None,
    reading: Reading | None = None,
) -> list[tuple[RunSpec, int]]:
    """The runs TARGETS need, optionally only some methods or environments."""
    figs = expand_targets(targets)
    keys = [k for fig in figs if needs_runs(fig) for k in fig.run_keys()]
    for flag, wanted, have in (
        ("--method", methods, sorted({m for _, m in keys})),
        ("--env", envs, sorted({e for e, _ in keys})),
    ):
        for w in wanted or []:
            if w not in have:
                raise UsageError(
                    f"{flag} {w}: not among the runs of {' '.join(targets)} "
                    f"(valid: {', '.join(have) or 'none'})"
                )
    plan: list[tuple[RunSpec, int]] = []
    seen = set()
    for fig in figs:
        if not needs_runs(fig):
            continue
        for spec in fig.specs(profile, overrides, reading):
            if (methods and spec.arm not in methods) or (envs and spec.env.id not in envs):
                continue
            for seed in seeds:
                key = (spec.config_hash, seed)
                if key not in seen:
                    seen.add(key)
                    plan.append((spec, seed))
    return plan


def figures_of(
    targets: list[str],
    profile: str,
    overrides: dict[str, str],
    reading: Reading | None = None,
) -> dict[str, list[str]]:
    """Config hash -> the ids of the TARGETS' figures that draw that run (for the plan)."""
    out: dict[str, list[str]] = {}
    for fig in expand_targets(targets):
        if needs_runs(fig):
            for spec in fig.specs(profile, overrides, reading):
                ids = out.setdefault(spec.config_hash, [])
                if fig.id not in ids:
                    ids.append(fig.id)
    return out
