"""Plot functions take data and an Axes and return it: check the lines, bands, labels."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from practicecli import plots
from practicecli.analysis import filter_correlation, linear_cka
from practicecli.networks import Torso


def test_plot_curves_draws_one_line_and_band_per_method_and_a_dotted_threshold():
    x = np.arange(5.0)
    curves = {
        "base": (x, x - 1, x + 1),
        "one-step": (2 * x, 2 * x - 1, 2 * x + 1),
    }
    fig, ax = plt.subplots()
    out = plots.plot_curves(
        ax, x, curves, xlabel="RL episodes", ylabel="return", threshold=0.0, n_seeds={"base": 5}
    )
    assert out is ax
    lines = ax.get_lines()
    assert len(lines) == 3  # two methods and the threshold
    assert np.array_equal(lines[1].get_ydata(), 2 * x)
    assert lines[2].get_linestyle() == ":" and list(lines[2].get_ydata()) == [0.0, 0.0]
    assert len(ax.collections) == 2  # one band per method
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0].endswith("(n=5)") and labels[-1] == "threshold"
    assert ax.get_xlabel() == "RL episodes" and ax.get_ylabel() == "return"
    plt.close(fig)


def test_plot_feature_grid_frames_the_chosen_filters():
    maps = np.random.default_rng(0).random((16, 3, 3))
    fig, ax = plt.subplots()
    plots.plot_feature_grid(ax, maps, [2, 7], "conv-3", columns=4)
    frames = [p for p in ax.patches if p.get_edgecolor()[:3] == (1.0, 0.0, 0.0)]
    assert len(frames) == 2
    assert ax.get_images()[0].get_array().shape == (4 * 4 + 1, 4 * 4 + 1)
    plt.close(fig)


def test_layer_similarity_of_identical_and_unrelated_networks():
    torch.manual_seed(0)
    x = torch.rand(64, 3, 80, 80)
    a, b = Torso(3, 80, 80), Torso(3, 80, 80)
    a2 = Torso(3, 80, 80)
    a2.load_state_dict(a.state_dict())
    with torch.no_grad():
        fa, fb, fa2 = a.features(x), b.features(x), a2.features(x)
    for layer in ("conv1", "conv3", "fc"):
        same = linear_cka(fa[layer].flatten(1).numpy(), fa2[layer].flatten(1).numpy())
        assert abs(same - 1.0) < 1e-6
    assert np.allclose(filter_correlation(fa["conv3"].numpy(), fa2["conv3"].numpy()), 1.0)
    # filter i of one random network against filter i of another: unrelated, about 0
    corr = filter_correlation(fa["conv3"].numpy(), fb["conv3"].numpy())
    assert abs(float(np.median(corr))) < 0.3
    # linear CKA, by contrast, stays high between unrelated random conv nets (about 0.9
    # at conv-3 here): why the report judges claim 7 by filter correlation instead
    assert linear_cka(fa["conv3"].flatten(1).numpy(), fb["conv3"].flatten(1).numpy()) > 0.8
