"""Plot functions: data and a matplotlib Axes in, the Axes out. No file I/O here."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import numpy as np
from matplotlib.axes import Axes

METHOD_LABELS = {
    "base": "Base DQN",
    "one-step": "Practice DQN (one-step)",
    "iterative": "Iterative practice",
    "shared": "Shared experience",
    "one-step-locked": "One-step, conv locked (no short practice)",
    "one-step-practice4x": "One-step, 4x practice",
}
METHOD_COLORS = {
    "base": "tab:blue",
    "one-step": "tab:orange",
    "iterative": "tab:green",
    "shared": "tab:red",
    "one-step-locked": "tab:purple",
    "one-step-practice4x": "tab:brown",
}


def plot_curves(
    ax: Axes,
    x: np.ndarray,
    curves: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    *,
    xlabel: str,
    ylabel: str,
    title: str = "",
    threshold: float | None = None,
    n_seeds: dict[str, int] | None = None,
    reference: tuple[np.ndarray, np.ndarray, str] | None = None,
    seed_lines: dict[str, np.ndarray] | None = None,
) -> Axes:
    """One line per method (mean over seeds) with its 95% band; dotted threshold line;
    an optional dashed ``reference`` curve (x, y, label), e.g. the oracle's.

    ``curves`` maps a method to (mean, low, high) on the common grid ``x``;
    ``seed_lines`` a method to its curve matrix (a row per seed), drawn faintly under.
    """
    if reference is not None:
        rx, ry, rlabel = reference
        ax.plot(rx, ry, color="dimgray", linestyle="--", linewidth=1.1, label=rlabel)
    for method, (mean, low, high) in curves.items():
        color = METHOD_COLORS.get(method)
        label = METHOD_LABELS.get(method, method)
        if n_seeds and method in n_seeds:
            label += f" (n={n_seeds[method]})"
        for row in (seed_lines or {}).get(method, []):
            ax.plot(x, row, color=color, linewidth=0.6, alpha=0.35, zorder=1)
        ax.plot(x, mean, color=color, label=label, linewidth=1.4, zorder=3)
        ax.fill_between(x, low, high, color=color, alpha=0.2, linewidth=0)
    if threshold is not None:
        ax.axhline(threshold, color="black", linestyle=":", linewidth=1.2, label="threshold")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return ax


def plot_image(ax: Axes, image: np.ndarray, title: str = "") -> Axes:
    """An observation as the agent sees it, pixel for pixel."""
    ax.imshow(image, interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    return ax


TABLE_TITLE_CHARS = 70  # a hyperparameter table's title wraps at this many characters


def plot_table(ax: Axes, rows: Sequence[Sequence[str]], header: Sequence[str], title: str) -> Axes:
    """A hyperparameter table drawn as a figure."""
    ax.axis("off")
    table = ax.table(
        cellText=[list(r) for r in rows],
        colLabels=list(header),
        loc="center",
        cellLoc="left",
        colLoc="left",
    )
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.scale(1.0, 1.3)
    import textwrap

    # wrapped to the table's width: a long title would otherwise run past both edges
    ax.set_title(textwrap.fill(title, width=TABLE_TITLE_CHARS), fontsize=9)
    return ax


def plot_feature_grid(
    ax: Axes, maps: np.ndarray, framed: Sequence[int], title: str, columns: int = 8
) -> Axes:
    """Filter maps (filters, h, w) as one mosaic, each map scaled to its own range;
    the filters in ``framed`` get a red frame."""
    from matplotlib.patches import Rectangle

    n, h, w = maps.shape
    rows = -(-n // columns)
    pad = 1
    mosaic = np.full((rows * (h + pad) + pad, columns * (w + pad) + pad), np.nan)
    for i in range(n):
        r, c = divmod(i, columns)
        m = maps[i]
        span = float(m.max() - m.min())
        scaled = (m - m.min()) / span if span > 0 else np.zeros_like(m)
        y, x = pad + r * (h + pad), pad + c * (w + pad)
        mosaic[y : y + h, x : x + w] = scaled
    ax.imshow(mosaic, cmap="gray", interpolation="nearest", vmin=0, vmax=1)
    for i in framed:
        r, c = divmod(int(i), columns)
        y, x = pad + r * (h + pad), pad + c * (w + pad)
        ax.add_patch(
            Rectangle((x - 1, y - 1), w + 1, h + 1, fill=False, edgecolor="red", linewidth=1.5)
        )
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    return ax
