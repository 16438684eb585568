"""The activation figures (Fig. 6.1, 6.2; claim 7): conv-3 maps of the practice network
after practice beside the Q network's after RL, the similarity pooled over seeds, and
each seed's dead filters stage by stage (``thesis/similarity.py`` computes them)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from practicecli.look import plots
from practicecli.look.origin import Drawn, Look, origin_of, save, setting_words
from practicecli.results import markdown, store
from practicecli.specs.readings import Reading
from practicecli.thesis import analysis
from practicecli.thesis.experiments import Figure, file_name

if TYPE_CHECKING:  # similarity imports torch: only where an activation figure is drawn
    from practicecli.thesis import similarity

FRAMED = 8  # filters framed red: the most different maps


def draw_activations(
    fig_def: Figure,
    results: store.Store,
    figures_dir: Path,
    profile: str | None,
    overrides: dict[str, str],
    reading: Reading | None = None,
    look: Look | None = None,
) -> Drawn:
    """Conv-3 maps of one state (the first seed's start state): the practice network
    after initial practice beside the Q network after RL training, the filters least
    alike over all states framed red with their correlation; the similarity pooled over
    every one-step seed and base DQN's reference beside it (claim 7, similarity.py)."""
    from practicecli.thesis import similarity

    fr = analysis.load_figure_runs(results, fig_def, profile, overrides, None, reading)
    panel = fig_def.panels[0]
    if (panel.env, "one-step") not in fr.runs:
        analysis.require_complete(fr)
    one = fr.runs[(panel.env, "one-step")]
    pooled = similarity.pool(one, fr.runs.get((panel.env, "base")))
    first = pooled.seeds[0]
    corr0 = first.conv3_correlation
    order = np.argsort(np.where(np.isnan(corr0), np.inf, corr0), kind="stable")
    framed = [int(i) for i in order[:FRAMED] if np.isfinite(corr0[i])]
    fig, axes = plt.subplots(
        1, 4, figsize=(15, 4.4), gridspec_kw={"width_ratios": [1, 1.6, 1.6, 1.2]}
    )
    state = similarity.states_of(one.spec, first.seed)[0]
    state = state if state.ndim == 3 and state.shape[-1] == 3 else state[-1]
    plots.plot_image(axes[0], state, "state (newest frame)" if state.ndim == 2 else "state")
    if state.ndim == 2:
        axes[0].images[0].set_cmap("gray")
    plots.plot_feature_grid(
        axes[1], first.practice_maps, framed, "conv-3, practice network after initial practice"
    )
    plots.plot_feature_grid(axes[2], first.trained_maps, framed, "conv-3, Q network after RL")
    corr = pooled.correlations
    ref = pooled.reference_share()
    lines = [
        f"{panel.env}, one-step, {len(one.seeds)} seed{'' if len(one.seeds) == 1 else 's'} pooled",
        f"profile {fr.profile}, {setting_words(one.spec)}",
        "",
        "conv-3 filter i vs filter i over",
        f"{len(similarity.states_of(one.spec, first.seed))} states, mean map removed:",
        f"  corr. median {np.median(corr):.2f}",
        f"  {np.mean(corr >= similarity.SAME_CORR):.0%} >= {similarity.SAME_CORR}",
        f"  dead in both (excluded): {pooled.dead}",
        f"  dead in one (scored 0): {pooled.dead_one}",
        "reference, base DQN init vs RL:",
        f"  {ref:.0%} >= {similarity.SAME_CORR}" if pooled.reference else "  (none)",
        "",
        f"red, seed {first.seed}: least alike",
        *[f"  filter {i}: corr {corr0[i]:.2f}" for i in framed],
        *_dead_lines(first),
        "",
        f"linear CKA, seed {first.seed} (untrained):",
        *[f"  {k}: {v:.3f} ({first.cka_untrained[k]:.3f})" for k, v in first.cka.items()],
        "fc is never transferred in one-step:",
        "its low similarity is by construction",
    ]
    axes[3].axis("off")
    axes[3].text(0.0, 1.0, "\n".join(lines), va="top", family="monospace", fontsize=7)
    fig.suptitle(fig_def.title, fontsize=10)
    name = file_name(fig_def, reading)
    used = {f"{panel.env}/one-step": len(one.seeds)}
    md = [
        f"# {fig_def.source}: {fig_def.title} (profile {fr.profile}, {setting_words(one.spec)}, "
        f"{len(one.seeds)} one-step seed{'' if len(one.seeds) == 1 else 's'})",
        "",
        markdown.table(
            [
                "seed",
                "live filters",
                "share with correlation >= 0.9",
                "dead in both",
                "dead in one only (scored 0)",
            ],
            [
                [s.seed, 64 - s.dead, f"{s.share_same:.3f}", s.dead, s.dead_one]
                for s in pooled.seeds
            ],
        ).rstrip(),
        "",
        f"Pooled: correlation median {np.median(corr):.3f} over {len(corr)} (seed, filter) "
        f"pairs. Reference (base DQN, conv-3 at initialisation vs after RL training): "
        + (f"{ref:.3f} of filters >= 0.9." if pooled.reference else pooled.reference_missing),
        "",
        *dead_table(pooled, len(similarity.states_of(one.spec, first.seed))),
        f"Framed red (seed {first.seed}): "
        + ", ".join(f"filter {i} ({corr0[i]:.2f})" for i in framed),
        "",
        markdown.table(
            ["layer", "linear CKA, practice vs Q after RL", "practice vs untrained"],
            [[k, f"{v:.4f}", f"{first.cka_untrained[k]:.4f}"] for k, v in first.cka.items()],
        ).rstrip(),
        "",
        "For one-step the dense layer (fc) is never transferred, so its low similarity "
        "holds by construction.",
    ]
    origin = origin_of(results, fr.profile, reading, None, used, envs=fig_def.envs())
    saved = save(fig, figures_dir, name, origin, look, md=md)
    return Drawn(fig_def.id, saved, fr.profile, used)


def _dead_stages(pooled: similarity.Pooled) -> list[str]:
    """The stages with dead-filter counts in any seed, in ``similarity``'s order."""
    from practicecli.thesis import similarity

    have = {k for s in pooled.seeds for k in s.dead_at}
    every = [name for name, _, _ in (*similarity.DEAD_STAGES, *similarity.BASE_STAGES)]
    return [name for name in every if name in have]


def _dead_lines(first: similarity.SeedSimilarity) -> list[str]:
    """The text panel's lines: the first seed's dead conv-3 filters, stage by stage."""
    from practicecli.thesis import similarity

    stages = [k for k, _, _ in similarity.DEAD_STAGES if k in first.dead_at]
    if not stages:
        return []
    return [
        "",
        f"dead conv-3 of 64, seed {first.seed}:",
        *[f"  {k}: {first.dead_at[k]['conv3']}" for k in stages],
    ]


def dead_table(pooled: similarity.Pooled, n_states: int) -> list[str]:
    """The sidecar's table of dead filters per seed and stage (conv-3 / conv-2)."""
    stages = _dead_stages(pooled)
    if not stages:
        return []
    rows = [
        [s.seed]
        + [
            f"{s.dead_at[k]['conv3']} / {s.dead_at[k]['conv2']}" if k in s.dead_at else "-"
            for k in stages
        ]
        for s in pooled.seeds
    ]
    return [
        f"Dead filters (all zeros over the {n_states} states), conv-3 / conv-2, of 64 each:",
        "",
        markdown.table(["seed", *stages], rows).rstrip(),
        "",
    ]
