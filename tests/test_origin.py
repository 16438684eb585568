"""A figure's provenance in its files: the same figure saved twice is the same bytes."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def test_a_figure_saved_twice_is_byte_identical(tmp_path):
    """PDFs carry no creation date, so redrawing the same runs changes no banked file."""
    from practicecli.look import origin

    paths = []
    src = origin.Origin("evidence/paper", "paper", "eps-per-step", "0123456789ab")
    for where in ("a", "b"):
        fig, ax = plt.subplots()
        ax.plot([0, 1, 2], [1, 0, 1])
        paths.append(origin.save(fig, tmp_path / where, "fig", src))
    for first, second in zip(*paths, strict=True):
        assert first.suffix == second.suffix and first.read_bytes() == second.read_bytes()
    assert b"CreationDate" not in paths[0][1].read_bytes()
