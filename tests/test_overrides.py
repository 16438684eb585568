"""`--set KEY=VALUE`: each value parsed against its field's type, bad ones named."""

from __future__ import annotations

import pytest

from practicecli.errors import UsageError
from practicecli.specs.overrides import apply_overrides
from practicecli.specs.profiles import resolve


def test_overrides_are_typed():
    s = apply_overrides(
        resolve("maze8", "iterative", "paper", None, "literal"),  # a per-episode ε
        {
            "dqn.batch_size": "32",
            "dqn.epsilon.kind": "linear",
            "env.layout_seed": "7",
            "schedule.iteration_frozen": "conv1,conv2",
            "env.map_file": "none",
        },
    )
    assert s.dqn.batch_size == 32 and s.dqn.epsilon.kind == "linear"
    assert s.env.layout_seed == 7 and s.schedule.iteration_frozen == ("conv1", "conv2")
    assert s.env.map_file is None


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("dqn.batch_size", "1.5", "expected an integer"),
        ("dqn.lr", "fast", "expected a number"),
        ("dqn.gamma", "1.5", "dqn.gamma=1.5"),
        ("schedule.initial_transfer", "conv9", "unknown layer 'conv9'"),
        ("method", "base", "fixed by the figure"),
        ("nope", "1", "unknown key"),
    ],
)
def test_bad_overrides(key, value, needle):
    with pytest.raises(UsageError, match=needle):
        apply_overrides(resolve("maze8", "base", "paper"), {key: value})
