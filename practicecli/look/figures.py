"""Draw a figure id from the store into files: the one place plots meet the disk."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from practicecli.envs import registry
from practicecli.errors import PracticeError, RunFailure
from practicecli.look import plots
from practicecli.look.activations import draw_activations
from practicecli.look.origin import Drawn, Look, Origin, origin_of, save, setting_words
from practicecli.results import markdown, stats, store
from practicecli.specs.config import METHODS, RunSpec, format_value
from practicecli.specs.profiles import resolve
from practicecli.specs.readings import Reading
from practicecli.thesis import analysis, oracle
from practicecli.thesis.experiments import THRESHOLDS, Figure, Panel, file_name


def _maze_image(spec: RunSpec) -> np.ndarray:
    env = registry.make_env(spec)
    obs, _ = env.reset(seed=0)
    env.close()
    return np.asarray(obs)


def draw_maze_layout(fig_def: Figure, figures_dir: Path, overrides: dict[str, str]) -> Drawn:
    fig, axes = plt.subplots(1, len(fig_def.panels), figsize=(4 * len(fig_def.panels), 4))
    for ax, panel in zip(np.atleast_1d(axes), fig_def.panels, strict=True):
        spec = resolve(panel.env, "base", "paper", overrides)
        size = registry.info(panel.env).grid
        plots.plot_image(ax, _maze_image(spec), f"Visual Maze ({size}x{size})")
    origin = origin_of(None, None, None)
    return Drawn(fig_def.id, save(fig, figures_dir, fig_def.id, origin), None, {})


Curves = dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]


def _panel_curves(
    fr: analysis.FigureRuns,
    panel: Panel,
    matrix_of: Callable[[analysis.MethodRuns], tuple[np.ndarray, np.ndarray]],
    estimator: str = "mean",
) -> tuple[np.ndarray, Curves, dict[str, int], dict[str, np.ndarray]]:
    """The estimator (mean by default) and 95% band over seeds of every method of a
    panel, on its common grid, drawn only where every seed of the method has a value
    (an Atari seed's curve starts when its first game ends and stops when its last does,
    at slightly different steps: a mean of one or two seeds there would jump); and each
    method's curve matrix (a row per seed)."""
    curves: Curves = {}
    n_seeds: dict[str, int] = {}
    matrices: dict[str, np.ndarray] = {}
    grid = np.array([])
    for method in panel.methods:
        runs = fr.runs[(panel.env, method)]
        grid, matrix = matrix_of(runs)
        mean, low, high, count = stats.curve_band(matrix, estimator=estimator)
        partial = count < len(matrix)
        mean, low, high = (np.where(partial, np.nan, a) for a in (mean, low, high))
        curves[method] = (mean, low, high)
        n_seeds[method] = len(runs.seeds)
        matrices[method] = matrix
    return grid, curves, n_seeds, matrices


def _used(panel: Panel, n_seeds: dict[str, int]) -> dict[str, int]:
    return {f"{panel.env}/{m}": n for m, n in n_seeds.items()}


def draw_atari_frame(fig_def: Figure, figures_dir: Path) -> Drawn:
    """A raw RGB frame of the game, as the emulator draws it (before preprocessing)."""
    from practicecli.envs.atari import GAMES, raw_frame

    game = fig_def.panels[0].env
    fig, ax = plt.subplots(figsize=(3.2, 4.2))
    plots.plot_image(ax, raw_frame(game), f"Atari 2600 {GAMES[game]}")
    origin = origin_of(None, None, None)
    return Drawn(fig_def.id, save(fig, figures_dir, fig_def.id, origin), None, {})


def draw_epsilon(
    fig_def: Figure,
    results: store.Store,
    figures_dir: Path,
    profile: str | None,
    overrides: dict[str, str],
    seeds: list[int] | None,
    reading: Reading | None = None,
    look: Look | None = None,
) -> Drawn:
    """ε as logged at the end of each episode of the runs (not recomputed)."""
    fr = analysis.load_figure_runs(results, fig_def, profile, overrides, seeds, reading)
    analysis.require_complete(fr)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    panel = fig_def.panels[0]
    grid, curves, n_seeds, _ = _panel_curves(fr, panel, analysis.epsilon_curves)
    used = _used(panel, n_seeds)
    plots.plot_curves(
        ax,
        grid,
        curves,
        xlabel="RL env steps",
        ylabel="ε (logged at episode ends)",
        title=f"{panel.env}  [profile {fr.profile_of(panel.env)}]",
        threshold=None,
        n_seeds=n_seeds,
    )
    fig.suptitle(fig_def.title, fontsize=10)
    origin = origin_of(results, fr.profile, reading, Look(), used, envs=fig_def.envs())
    saved = save(fig, figures_dir, file_name(fig_def, reading), origin, look)
    return Drawn(fig_def.id, saved, fr.profile, used)


def draw_reward(
    fig_def: Figure,
    results: store.Store,
    figures_dir: Path,
    profile: str | None,
    overrides: dict[str, str],
    seeds: list[int] | None,
    reading: Reading | None = None,
    look: Look | None = None,
) -> Drawn:
    look = look or Look()
    fr = analysis.load_figure_runs(results, fig_def, profile, overrides, seeds, reading)
    analysis.require_complete(fr)
    n = len(fig_def.panels)
    fig, axes = plt.subplots(1, n, figsize=(6.4 * n, 4.4), squeeze=False)
    used: dict[str, int] = {}
    notes: list[str] = []  # the sidecar's words on what is drawn beyond the curves
    for ax, panel in zip(axes[0], fig_def.panels, strict=True):
        grid, curves, n_seeds, matrices = _panel_curves(
            fr, panel, lambda runs: analysis.seed_curves(runs)[:2], look.estimator
        )
        used |= _used(panel, n_seeds)
        maze = registry.is_grid(panel.env)
        if fig_def.threshold is not None:
            notes.append(
                f"Dotted black line ({panel.env}): the threshold {THRESHOLDS[panel.env]:g} "
                "that time to threshold is measured against (docs/methods.md)."
            )
        title = f"{panel.label} {panel.env}".strip()
        spec = fr.runs[(panel.env, panel.methods[0])].spec
        reference = None
        if maze:  # every method of a panel shares the reading's ε schedule and cap
            o = oracle.oracle_for(spec, THRESHOLDS[panel.env])
            reached = o.first_threshold_episode or "never"
            x = np.arange(1, len(o.expected_return) + 1, dtype=float)
            label = f"optimal policy, same ε (oracle; 10-ep. mean at 0: ep. {reached})"
            reference = (x, o.expected_return, label)
        plots.plot_curves(
            ax,
            grid + 1 if maze else grid,
            curves,
            xlabel="RL episodes" if maze else "RL env steps",
            ylabel=("return per episode" if maze else "mean return of the last 100 episodes")
            + ("" if look.estimator == "mean" else f" ({look.words().split(' over')[0]})"),
            title=f"{title}  [profile {fr.profile_of(panel.env)}, {setting_words(spec)}]",
            threshold=THRESHOLDS[panel.env] if fig_def.threshold is not None else None,
            n_seeds=n_seeds,
            reference=reference,
            seed_lines=matrices if look.seed_lines else None,
        )
        if fig_def.convergence_lines:
            # The thesis's dotted lines (Fig. 5.7): the convergence levels of the methods.
            from practicecli.thesis.judging import convergence_level

            methods = fig_def.convergence_lines
            levels = {m: convergence_level(fr.runs[(panel.env, m)]) for m in methods}
            notes.append(
                f"Dotted lines ({panel.env}): the convergence levels, as the thesis draws them "
                "(the mean over seeds of each seed's mean return of the episodes ending in the "
                "last 10% of the budget): "
                + ", ".join(f"{m} {v:.2f}" for m, v in levels.items())
                + "."
            )
            for method, level in levels.items():
                color = plots.METHOD_COLORS[method]
                ax.axhline(level, color=color, linestyle=":", linewidth=1.2)
                ax.annotate(
                    f"convergence {method} {level:.1f}",
                    (0.01, level),
                    color=color,
                    xycoords=("axes fraction", "data"),
                    fontsize=7,
                    va="bottom",
                )
        if maze:
            # Early random episodes score down to -2500; keep the learning visible.
            lows = np.concatenate([c[1] for c in curves.values()])
            lows = lows[np.isfinite(lows)]
            if len(lows):
                ax.set_ylim(bottom=max(float(np.min(lows)), -600.0), top=40.0)
    fig.suptitle(fig_def.title, fontsize=10)
    origin = origin_of(results, fr.profile, reading, look, used, envs=fig_def.envs())
    name = file_name(fig_def, reading) + look.suffix()
    md = [f"# {name}: {fig_def.title}", "", *notes] if notes else None
    return Drawn(fig_def.id, save(fig, figures_dir, name, origin, look, md=md), fr.profile, used)


TABLE5_1_ROWS = [
    ("Mini-batch size", "dqn.batch_size"),
    ("Replay buffer size", "dqn.replay_capacity"),
    ("Target network update frequency: unit", "dqn.target_update_unit"),
    ("  period in env steps (unit env_steps)", "dqn.target_update_env_steps"),
    ("  period in episodes (unit episodes)", "dqn.target_update_episodes"),
    ("Discount factor", "dqn.gamma"),
    ("Learning rate (practice, Adam)", "practice.lr"),
    ("Learning rate (RL training, RMSprop)", "dqn.lr"),
    ("RMSprop decay (α, Keras ρ)", "dqn.rmsprop_alpha"),
    ("RMSprop ε", "dqn.rmsprop_eps"),
    ("Epsilon: start * decay^n, decay", "dqn.epsilon.decay"),
    ("  n counts RL (episode | step)", "dqn.epsilon.clock"),
    ("  floor", "dqn.epsilon.end"),
    ("RL budget d_tr(0) (episodes)", "schedule.rl_budget"),
    ("Max steps per episode", "env.max_episode_steps"),
    ("Practice memory n_pr (transitions)", "practice.memory_size"),
    ("Initial practice d_pr(0) (gradient steps)", "practice.initial_steps"),
    ("Iterations N_iter", "schedule.n_iter"),
    ("Short RL training d_tr(k) (episodes)", "schedule.iteration_rl"),
    ("Short practice d_pr(k) (gradient steps)", "practice.iteration_steps"),
    ("Iterative: conv layers locked from", "schedule.freeze_start"),
    ("Iterative: locked in", "schedule.freeze_networks"),
]


TABLE5_2_ROWS = [
    ("Mini-batch size", "dqn.batch_size"),
    ("Replay buffer size", "dqn.replay_capacity"),
    ("Target network update frequency (env steps)", "dqn.target_update_env_steps"),
    ("Discount factor", "dqn.gamma"),
    ("Learning rate (practice, Adam)", "practice.lr"),
    ("Learning rate (RL training, RMSprop)", "dqn.lr"),
    ("Epsilon: linear from", "dqn.epsilon.start"),
    ("Epsilon: linear to", "dqn.epsilon.end"),
    ("Epsilon decay (env steps; practice methods)", "dqn.epsilon.decay_steps"),
    ("Updates: one per (env steps)", "dqn.train_every"),
    ("Learning starts (env steps)", "dqn.learning_starts"),
    ("RL budget d_tr(0) (env steps)", "schedule.rl_budget"),
    ("Early stopping", "schedule.early_stop"),
    ("Practice memory n_pr (transitions)", "practice.memory_size"),
    ("Initial practice d_pr(0) (gradient steps)", "practice.initial_steps"),
    ("Practice target", "practice.target"),
    ("Iterations N_iter", "schedule.n_iter"),
    ("Short RL training d_tr(k) (env steps)", "schedule.iteration_rl"),
    ("Short practice d_pr(k) (gradient steps)", "practice.iteration_steps"),
    ("Shared: RL before practice d_itr(0) (env steps)", "schedule.shared_initial_rl"),
    ("Shared: delayed practice d_pr(0) (gradient steps)", "schedule.shared_initial_practice"),
]


def table_rows(spec: RunSpec) -> list[tuple[str, str]]:
    from practicecli.specs.config import flatten

    flat = flatten(spec)
    rows = TABLE5_1_ROWS if registry.is_grid(spec.env.id) else TABLE5_2_ROWS
    return [(label, format_value(flat[key])) for label, key in rows]


def draw_table(
    fig_def: Figure,
    results: store.Store,
    figures_dir: Path,
    profile: str | None,
    overrides: dict[str, str],
    reading: Reading | None = None,
    look: Look | None = None,
) -> Drawn:
    """The hyperparameters of the runs actually in the store (else of the profile)."""
    panel = fig_def.panels[0]
    used_profile = profile or "paper"
    spec = resolve(panel.env, "iterative", used_profile, overrides, reading)
    if profile is None and results.runs.is_dir():
        # Prefer a profile whose runs exist: the table says what was actually run.
        envs = fig_def.describes or (panel.env,)
        for prof in ("paper", "quick", "smoke"):
            cands = [resolve(e, m, prof, overrides, reading) for e in envs for m in METHODS]
            if any(results.find_runs(c) for c in cands):
                spec, used_profile = resolve(panel.env, "iterative", prof, overrides, reading), prof
                break
    rows = table_rows(spec)
    if not registry.is_grid(spec.env.id):  # base DQN has its own ε schedule (Fig. 5.6)
        base = resolve(panel.env, "base", used_profile, overrides, reading)
        at = next(i for i, r in enumerate(rows) if r[0].startswith("Epsilon decay"))
        rows.insert(
            at + 1,
            ("Epsilon decay (env steps; base DQN)", format_value(base.dqn.epsilon.decay_steps)),
        )
    title = f"{fig_def.source}: {fig_def.title} (profile {used_profile}, reading {spec.reading})"
    md = [f"# {title}", "", markdown.table(["Hyperparameter", "Value"], rows).rstrip()]
    name = file_name(fig_def, reading)
    fig, ax = plt.subplots(figsize=(7, 0.35 * len(rows) + 1))
    plots.plot_table(ax, rows, ("Hyperparameter", "Value"), title)
    origin = origin_of(results, used_profile, reading, envs=[spec.env.id])
    saved = save(fig, figures_dir, name, origin, look, md=md, exts=("png",))
    return Drawn(fig_def.id, saved, used_profile, {})


def draw(
    fig_def: Figure,
    results: store.Store,
    figures_dir: Path,
    profile: str | None = None,
    overrides: dict[str, str] | None = None,
    seeds: list[int] | None = None,
    reading: Reading | None = None,
    look: Look | None = None,
) -> Drawn:
    """Draw one figure or table under one reading; raise a PracticeError saying why it
    cannot be drawn."""
    ov = overrides or {}
    if fig_def.kind == "maze_layout":
        return draw_maze_layout(fig_def, figures_dir, ov)
    if fig_def.kind == "atari_frame":
        return draw_atari_frame(fig_def, figures_dir)
    if fig_def.kind == "reward":
        return draw_reward(fig_def, results, figures_dir, profile, ov, seeds, reading, look)
    if fig_def.kind == "epsilon":
        return draw_epsilon(fig_def, results, figures_dir, profile, ov, seeds, reading, look)
    if fig_def.kind == "activations":
        return draw_activations(fig_def, results, figures_dir, profile, ov, reading, look)
    if fig_def.kind == "table":
        return draw_table(fig_def, results, figures_dir, profile, ov, reading, look)
    raise RunFailure(f"{fig_def.id}: the {fig_def.kind} figures are not drawn by this version yet")


__all__ = ["Drawn", "Look", "Origin", "PracticeError", "draw"]
