"""Plot functions take data and an Axes and return it: check the lines, bands, labels."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
import torch

from practicecli.agent.networks import Torso
from practicecli.look import plots
from practicecli.thesis.similarity import filter_correlation, linear_cka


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
    same = filter_correlation(fa["conv3"].numpy(), fa2["conv3"].numpy())
    live = ~np.isnan(same)  # a filter dead in both networks is excluded, not "identical"
    assert live.sum() > 32 and np.allclose(same[live], 1.0)
    # filter i of one random network against filter i of another: unrelated, about 0
    corr = filter_correlation(fa["conv3"].numpy(), fb["conv3"].numpy())
    assert abs(float(np.nanmedian(corr))) < 0.3
    # linear CKA, by contrast, stays high between unrelated random conv nets (about 0.9
    # at conv-3 here): why the report judges claim 7 by filter correlation instead
    assert linear_cka(fa["conv3"].flatten(1).numpy(), fb["conv3"].flatten(1).numpy()) > 0.8


def test_filter_correlation_subtracts_each_filters_mean_map_and_excludes_dead_filters():
    # 4 states, 3 filters, 1x2 maps. Filter 0 in b = filter 0 in a plus a large static
    # background: identical once each filter's mean map over the states is subtracted.
    a = np.zeros((4, 3, 1, 2))
    a[:, 0, 0, 0] = [1.0, 2.0, 3.0, 4.0]
    a[:, 1, 0, 1] = [1.0, 0.0, 1.0, 0.0]
    b = a.copy()
    b[:, 0, 0, 1] += 100.0  # a static background, bright where a's map is dark
    b[:, 1, 0, 1] = [0.0, 1.0, 0.0, 1.0]  # anti-correlated
    corr = filter_correlation(a, b)  # filter 2 is zero in both: dead
    assert corr[0] == pytest.approx(1.0) and corr[1] == pytest.approx(-1.0)
    assert np.isnan(corr[2])
    # without subtracting the mean map the background would dominate: Pearson over
    # the flattened maps of filter 0 is negative
    raw = np.corrcoef(a[:, 0].ravel(), b[:, 0].ravel())[0, 1]
    assert raw < 0
    # a filter that varies in one network and is constant (not dead) in the other: 0
    c = a.copy()
    c[:, 1] = 5.0
    assert filter_correlation(a, c)[1] == 0.0


def test_pooling_counts_dead_filters_and_shares_per_seed():
    from practicecli.thesis.similarity import Pooled, SeedSimilarity

    def seed(i, corr):
        return SeedSimilarity(i, np.array(corr), {}, {}, np.zeros((3, 1, 1)), np.zeros((3, 1, 1)))

    pooled = Pooled([seed(0, [0.95, 0.5, np.nan]), seed(1, [0.99, 0.92, 0.1])])
    assert pooled.dead == 1
    assert pooled.shares.tolist() == [0.5, pytest.approx(2 / 3)]  # live filters only
    assert sorted(pooled.correlations.tolist()) == [0.1, 0.5, 0.92, 0.95, 0.99]
    pooled.reference = {0: np.array([0.2, 0.95, np.nan])}
    assert pooled.reference_share() == 0.5
