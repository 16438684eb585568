"""Named variants of the four methods: the project's own arms, each a method with a few
values changed, drawn beside the methods under its own name (``Figure`` panels list it
like a method). A variant is data: its method, where it is defined, what it changes and
why, declared with its verdict rule before its runs (``claims.py``).

A variant's values are in its runs' content hash like any ``--set``; its name is a label
(``RunSpec.variant``) carried by the rows' ``method`` column and the run's directory name,
so its runs are never counted as the plain method's.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from practicecli.specs.config import ATARI_ENVS, MAZE_ENVS, RunSpec


@dataclass(frozen=True)
class Variant:
    name: str
    method: str  # the method it varies
    envs: tuple[str, ...]  # the environments it is defined on
    words: str  # what it changes, in a sentence
    why: str  # the question it answers
    apply: Callable[[RunSpec], RunSpec]  # the resolved method spec -> the variant's


def _locked(spec: RunSpec) -> RunSpec:
    return dataclasses.replace(
        spec, schedule=dataclasses.replace(spec.schedule, lock_after_transfer=True)
    )


def _practice4x(spec: RunSpec) -> RunSpec:
    p = spec.practice
    return dataclasses.replace(
        spec, practice=dataclasses.replace(p, initial_steps=4 * p.initial_steps)
    )


VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant(
            "one-step-locked",
            "one-step",
            MAZE_ENVS,
            "one-step with the conv layers of both networks locked right after the "
            "transfer, as iterative locks them on the maze, and no short practices",
            "attribution: is iterative's 8x8 gain the lock or the iterations? (issue 38)",
            _locked,
        ),
        Variant(
            "one-step-practice4x",
            "one-step",
            ATARI_ENVS,
            "one-step with four times the initial practice updates (20,000 at quick, "
            "where one-step makes 5,000)",
            "sensitivity: do the 100k verdicts depend on quick's shrunk practice? (issue 37)",
            _practice4x,
        ),
    )
}


def get(name: str) -> Variant | None:
    return VARIANTS.get(name)
