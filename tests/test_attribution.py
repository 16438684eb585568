"""The attribution arm's declared rule: which of lock, early transfer and iterations an
effect is put down to."""

from __future__ import annotations

import pytest

from practicecli.thesis import attribution


@pytest.mark.parametrize(
    ("lock", "same", "iterations", "want"),
    [
        ("supported", "supported", "not supported", "the lock"),
        ("supported", "inconclusive", "supported", "both"),
        ("not supported", "not supported", "supported", "the iterations"),
        ("inconclusive", "supported", "inconclusive", "not attributed"),
        ("supported", "inconclusive", "inconclusive", "not attributed"),
    ],
)
def test_attribution_rule(lock, same, iterations, want):
    assert attribution.attribute(lock, same, iterations) == want
