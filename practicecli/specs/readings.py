"""Readings: named, switchable answers to the settings the thesis leaves open.

A reading is a set of ``--set`` overrides applied to the paper spec of the
environments it covers (the maze: Table 5.1 is where the text is ambiguous), before a
profile shrinks the budgets. ``literal`` is the text as printed; the others say which
passage they rest on and why they are plausible. ``docs/readings.md`` records the
evidence that chose the default. A user's own reading is a TOML file::

    name = "my-reading"
    why = "..."            # optional
    passage = "..."        # optional
    envs = ["maze8", "maze16"]   # optional, default: the maze

    [overrides]
    "dqn.epsilon.clock" = "step"
    "dqn.epsilon.end" = 0.01

This module holds data only; it imports ``config`` lazily (config imports it).
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from practicecli.errors import UsageError

if TYPE_CHECKING:
    from practicecli.specs.config import RunSpec

MAZE = ("maze8", "maze16")


@dataclass(frozen=True)
class Reading:
    """One way of reading the thesis's open settings."""

    name: str
    overrides: tuple[tuple[str, str], ...]  # (``--set`` key, value) pairs
    why: str  # why the reading is plausible
    passage: str  # the thesis passage it rests on
    envs: tuple[str, ...] = MAZE  # the environments it changes

    def apply(self, spec: RunSpec) -> RunSpec:
        """The spec with this reading's overrides, if it covers the spec's environment."""
        from practicecli.specs.overrides import apply_overrides

        if spec.env.id not in self.envs or not self.overrides:
            return spec
        try:
            return apply_overrides(spec, dict(self.overrides))
        except UsageError as exc:
            raise UsageError(f"reading {self.name}: {exc}") from None

    def label_for(self, env: str) -> str:
        """The reading a run of ``env`` is labelled with: this one where it changes
        something, else ``literal`` (the text as printed)."""
        return self.name if env in self.envs and self.overrides else LITERAL

    def label_for_all(self, envs: Iterable[str]) -> str:
        """The label of runs of several environments: ``label_for`` where it is one for
        all of them (an Atari figure or claim under any reading: ``literal``), else this
        reading's name."""
        labels = {self.label_for(e) for e in envs}
        return labels.pop() if len(labels) == 1 else self.name

    def describe_overrides(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.overrides) or "(none: the defaults)"


LITERAL = "literal"
_EPS_STEP = (("dqn.epsilon.clock", "step"), ("dqn.epsilon.end", "0.01"))
_TARGET_EPISODE = (("dqn.target_update_unit", "episodes"), ("dqn.target_update_episodes", "1"))
_KERAS_RMSPROP = (("dqn.rmsprop_alpha", "0.9"), ("dqn.rmsprop_eps", "1e-07"))

READINGS: dict[str, Reading] = {
    r.name: r
    for r in [
        Reading(
            LITERAL,
            (),
            "The text as printed, with PyTorch's defaults where it names no value: "
            "ε = 0.99^episode (no floor); the target network synced every env step, which "
            "is no separate target network; RMSprop α = 0.99, ε = 1e-8, not centred; the "
            "conv layers of both networks locked right after the initial transfer in "
            "iterative; n_pr = 10,000 random transitions.",
            'Table 5.1: "Epsilon 0.99 times episode number", "Target network update '
            'frequency 1"; Section 5.4.1: "the weights Θ_tr(0) are locked after transferred '
            "from Θ_pr(0), i.e. the weights are not fine tuned during followup practice and "
            'training (k ≥ 1)"; Section 4.1: "minimized using RMSprop optimization".',
        ),
        Reading(
            "eps-per-step",
            _EPS_STEP,
            "The table gives ε's factor but not its clock. The Keras DQN tutorials of "
            "2017-2019 multiply ε by 0.99 after every replay step and floor it at 0.01. Read "
            "per episode, even the optimal policy's 10-episode mean reaches 0 only after "
            "about 125 episodes on 8x8 and 200 on 16x16, later than the 50 episodes the "
            "thesis reports on 16x16 (`practice oracle`).",
            'Table 5.1: "Epsilon 0.99 times episode number"; Section 5.4.1: "Iterative '
            'practice reaches threshold of 0 after 50 episodes".',
        ),
        Reading(
            "target-per-episode",
            _TARGET_EPISODE,
            "The target period has no unit. Every maze budget in the thesis counts "
            "episodes (300 episodes, 20 per iteration), and a period of one env step would "
            "mean no target network at all, which the text never says.",
            'Table 5.1: "Target network update frequency 1" (Table 5.2: 10000 on Atari, '
            'env steps); Section 2: the target network is updated "after certain number '
            'of iterations".',
        ),
        Reading(
            "keras-rmsprop",
            _KERAS_RMSPROP,
            "The thesis names RMSprop without its decay. A 2019 implementation most likely "
            "used keras.optimizers.RMSprop, whose defaults are ρ = 0.9 and ε = 1e-7 "
            "(PyTorch's: α = 0.99, ε = 1e-8).",
            'Section 4.1: "The loss is minimized using RMSprop optimization [36]" (no '
            "decay or ε given).",
        ),
        Reading(
            "careful",
            _EPS_STEP + _TARGET_EPISODE + _KERAS_RMSPROP,
            "Each open setting read the way a 2019 Keras implementation of this text most "
            "likely ran it: ε decayed per env step with a floor of 0.01, the target synced "
            "once per episode (the maze's unit), Keras's RMSprop. Freezing and n_pr stay "
            "as printed.",
            "Table 5.1 (ε, target period); Section 4.1 (RMSprop).",
        ),
        Reading(
            "freeze-after-first-rl",
            (("schedule.freeze_start", "first_short_practice"),),
            "Iterative's lock could start with the first short practice, so that the first "
            "RL spell still fine-tunes the transferred conv layers. The text's k ≥ 1 "
            "includes the first RL spell (d_tr(k), k in [1, N_iter]), so this is the "
            "weaker reading; it is here to separate the freezing's effect from the short "
            "practice's (docs/readings.md).",
            'Section 5.4.1: "not fine tuned during followup practice and training (k ≥ 1)"; '
            'Section 4.2: "d_tr(k), k in [1, N_iter]".',
        ),
    ]
}

# The reading a spec is resolved under when none is named (docs/readings.md says why).
DEFAULT_READING = "eps-per-step"  # chosen by choose_default on the study (docs/readings.md)


def get(reading: Reading | str | None) -> Reading:
    """A reading by name or TOML path (None: the default reading)."""
    if isinstance(reading, Reading):
        return reading
    if reading is None:
        return READINGS[DEFAULT_READING]
    if reading in READINGS:
        return READINGS[reading]
    if reading.endswith(".toml") or Path(reading).is_file():
        return load_file(Path(reading))
    raise UsageError(
        f"--reading {reading}: unknown reading (valid: {', '.join(READINGS)}, or a .toml file)"
    )


def load_file(path: Path) -> Reading:
    """A user's reading from TOML, validated like ``--set`` against a maze spec."""
    from practicecli.specs.config import ENVS
    from practicecli.specs.paper import paper_spec

    try:
        data: dict[str, Any] = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UsageError(f"--reading {path}: cannot be read ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UsageError(f"--reading {path}: not valid TOML ({exc})") from None
    known = {"name", "why", "passage", "envs", "overrides"}
    extra = sorted(set(data) - known)
    if extra:
        raise UsageError(
            f"--reading {path}: unknown key {extra[0]!r} (valid: {', '.join(sorted(known))})"
        )
    name = data.get("name")
    if not isinstance(name, str) or not name or name == "custom":
        raise UsageError(f"--reading {path}: needs name = \"...\" (not 'custom')")
    if name in READINGS:
        raise UsageError(
            f"--reading {path}: name {name!r} is a built-in reading; choose another name"
        )
    raw = data.get("overrides", {})
    if not isinstance(raw, dict) or not raw:
        raise UsageError(f"--reading {path}: needs an [overrides] table of KEY = value")
    envs = data.get("envs", list(MAZE))
    if not isinstance(envs, list) or not envs or any(e not in ENVS for e in envs):
        raise UsageError(f"--reading {path}: envs = {envs!r} (valid: {', '.join(ENVS)})")
    overrides = tuple((str(k), _toml_value(v)) for k, v in raw.items())
    reading = Reading(
        name,
        overrides,
        str(data.get("why", "")),
        str(data.get("passage", "")),
        tuple(envs),
    )
    for env in reading.envs:  # validate every key and value now, naming the file
        for method in ("base", "one-step", "iterative", "shared"):
            try:
                reading.apply(paper_spec(env, method))
            except UsageError as exc:
                raise UsageError(f"--reading {path}: {exc}") from None
    return reading


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return ",".join(str(x) for x in v)
    return str(v)


def text_distance(reading: Reading) -> int:
    """How far a reading is from the text as printed: the settings it overrides."""
    return len(reading.overrides)


def choose_default(feasible: dict[str, bool], base_learned: dict[str, int]) -> str:
    """The decision rule of docs/readings.md, declared before the study's runs.

    Among the readings under which the thesis's reported maze numbers are feasible for
    the oracle (``feasible``), the one under which base DQN ends above the threshold on
    the most seeds (``base_learned``: seeds whose mean return over the last 10% of the
    budget is >= 0); ties go to the reading closest to the text (fewest overrides, then
    the order of ``READINGS``). If no reading is feasible, ``literal``.
    """
    order = list(READINGS)
    candidates = [n for n, ok in feasible.items() if ok]
    if not candidates:
        return LITERAL
    missing = [n for n in candidates if n not in base_learned]
    if missing:
        raise ValueError(f"no learning result for feasible reading(s) {', '.join(missing)}")

    def rank(name: str) -> tuple[int, int, int]:
        r = get(name)
        pos = order.index(name) if name in order else len(order)
        return (-base_learned[name], text_distance(r), pos)

    return min(candidates, key=rank)
