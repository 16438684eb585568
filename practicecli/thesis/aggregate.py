"""Seed aggregation into parquet: one row per (panel, env, method, x)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from rich.console import Console

from practicecli.errors import PracticeError
from practicecli.results import files, stats, store
from practicecli.specs.readings import Reading
from practicecli.thesis import analysis
from practicecli.thesis.experiments import Figure, file_name


def aggregate_figure(
    results: store.Store, fig: Figure, profile: str | None, reading: Reading | None = None
) -> pd.DataFrame:
    """Mean, 95% bootstrap band, IQM and seed count of every curve of a reward figure
    (or of the logged ε of an epsilon figure), on a common x grid per panel."""
    fr = analysis.load_figure_runs(results, fig, profile, reading=reading)
    analysis.require_complete(fr)
    frames = []
    for panel in fig.panels:
        for method in panel.methods:
            runs = fr.runs[(panel.env, method)]
            if fig.kind == "epsilon":
                grid, matrix = analysis.epsilon_curves(runs)
                unit = "env steps"
            else:
                grid, matrix, unit = analysis.seed_curves(runs)
            mean, low, high, count = stats.curve_band(matrix)
            iqm = np.array([stats.iqm(matrix[:, j]) for j in range(matrix.shape[1])])
            frames.append(
                pd.DataFrame(
                    {
                        "figure": fig.id,
                        "panel": panel.label or "-",
                        "env": panel.env,
                        "method": method,
                        "profile": fr.profile_of(panel.env),
                        "reading": runs.reading,
                        "x": grid + 1 if unit == "episodes" else grid,
                        "x_unit": unit,
                        "mean": mean,
                        "ci_low": low,
                        "ci_high": high,
                        "iqm": iqm,
                        "n_seeds": count.astype("int64"),
                    }
                )
            )
    return pd.concat(frames, ignore_index=True)


def aggregate_figures(
    results: store.Store,
    figs: list[Figure],
    profile: str | None,
    console: Console,
    reading: Reading | None = None,
) -> tuple[list[Path], list[str]]:
    written: list[Path] = []
    failed: list[str] = []
    for fig in figs:
        if fig.kind not in ("reward", "epsilon"):
            continue
        try:
            df = aggregate_figure(results, fig, profile, reading)
        except PracticeError as exc:
            console.print(f"error: {exc}", markup=False, soft_wrap=True)
            failed.append(fig.id)
            continue
        path = results.root / "aggregate" / f"{file_name(fig, reading)}.parquet"
        files.write_frame(path, df)
        written.append(path)
    return written, failed


def summary(df: pd.DataFrame) -> dict[str, Any]:
    return {"rows": len(df), "methods": sorted(df["method"].unique())}
