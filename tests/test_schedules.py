"""ε by episode and by step, pinned by hand-computed values."""

from __future__ import annotations

import math

import pytest

from practicecli.agent.schedules import epsilon
from practicecli.specs.config import EpsilonConfig


@pytest.mark.parametrize(
    ("episode", "expected"), [(0, 1.0), (1, 0.99), (2, 0.9801), (10, 0.904382), (300, 0.049041)]
)
def test_exponential_epsilon_table(episode, expected):
    assert epsilon(EpsilonConfig(), episode, 0) == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize(
    ("step", "expected"), [(0, 1.0), (125_000, 0.55), (250_000, 0.1), (2_000_000, 0.1)]
)
def test_linear_epsilon_table(step, expected):
    cfg = EpsilonConfig(kind="linear", start=1.0, end=0.1, decay_steps=250_000)
    assert epsilon(cfg, 0, step) == pytest.approx(expected)


def test_linear_epsilon_base_schedule_midpoint():
    cfg = EpsilonConfig(kind="linear", start=1.0, end=0.1, decay_steps=1_000_000)
    assert epsilon(cfg, 0, 500_000) == pytest.approx(0.55)
    assert math.isclose(epsilon(cfg, 0, 1_000_000), 0.1)
