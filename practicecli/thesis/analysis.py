"""From stored runs to curves and per-method metrics (no plotting, no file writes).

A figure and a profile resolve to specs; a spec's config hash finds its runs in the
store. Maze curves are per-episode returns (x: RL episodes); Atari curves are the
mean return of the last 100 episodes against RL env steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from practicecli.envs import registry
from practicecli.errors import RunFailure
from practicecli.results import stats
from practicecli.results.store import RunDir, Store
from practicecli.specs import readings
from practicecli.specs.config import PROFILES, RunSpec
from practicecli.specs.methods import build_schedule
from practicecli.specs.readings import DEFAULT_READING, Reading
from practicecli.thesis.experiments import FIGURES, Figure

MAZE_THRESHOLD_WINDOW = 10  # episodes: the moving average that must reach the threshold
ATARI_WINDOW = 100  # episodes: "mean reward of the last 100 episodes"


@dataclass
class MethodRuns:
    """The finished runs of one (environment, method, configuration)."""

    spec: RunSpec
    seeds: list[int]
    episodes: pd.DataFrame  # every training episode row of these seeds (kind train)
    run_dirs: dict[int, RunDir] = field(default_factory=dict)
    evals: pd.DataFrame = field(default_factory=pd.DataFrame)  # greedy rows (kind eval)
    # the final evaluation's rows (kind eval, phase one past the schedule: eval.final_*)
    final_evals: pd.DataFrame = field(default_factory=pd.DataFrame)
    # seed -> its manifest's device, with the GPU's name its sessions recorded on cuda
    devices: dict[int, str] = field(default_factory=dict)

    @property
    def env(self) -> str:
        return self.spec.env.id

    @property
    def reading(self) -> str:
        return self.spec.reading

    @property
    def method(self) -> str:
        return self.spec.arm


@dataclass
class FigureRuns:
    figure: Figure
    profiles: dict[str, str]  # env -> the profile its panel's runs were found at
    runs: dict[tuple[str, str], MethodRuns]
    missing: list[tuple[str, str]]  # (env, method) with no finished run
    reading: str = DEFAULT_READING  # the reading whose runs these are

    @property
    def profile(self) -> str:
        """The figure's profile, or "paper for maze8, quick for maze16" where its panels
        were found at different ones (each panel is labelled with its own)."""
        return profile_label(self.profiles)

    def profile_of(self, env: str) -> str:
        return self.profiles[env]


def profile_label(profiles: dict[str, str]) -> str:
    """ "paper", or "paper for maze8, quick for maze16" where environments differ."""
    distinct = set(profiles.values())
    if len(distinct) == 1:
        return distinct.pop()
    return ", ".join(f"{p} for {env}" for env, p in profiles.items())


def command_for(
    fig_id: str,
    profile: str,
    seeds: int = 5,
    env: str | None = None,
    reading: str = DEFAULT_READING,
) -> str:
    only = f" --env {env}" if env else ""
    named = f" --reading {reading}" if reading != DEFAULT_READING else ""
    return f"practice run {fig_id}{only} --seeds {seeds} --profile {profile}{named}"


def load_figure_runs(
    results: Store,
    fig: Figure,
    profile: str | None = None,
    overrides: dict[str, str] | None = None,
    seeds: list[int] | None = None,
    reading: Reading | str | None = None,
) -> FigureRuns:
    """Finished runs for every (env, method) of a figure, under one reading (default:
    the default reading). Runs are found by content hash, so two readings' runs are
    never mixed.

    With no profile given, each panel (environment) takes the most complete profile
    present for it, paper first, so a figure may show a paper-profile 8x8 panel beside a
    quick 16x16 one; each panel is labelled with its profile. A panel with no runs at any
    profile takes the profile of the figure's first panel that has some, else the one
    profile all the store's finished runs share (a store of quick Atari runs is told to
    make its missing games at quick too), else paper.
    """
    results.check_schema()
    candidates = [profile] if profile else list(PROFILES)
    out = FigureRuns(fig, {}, {}, [], readings.get(reading).name)
    empty: list[str] = []
    for env in dict.fromkeys(p.env for p in fig.panels):
        best: tuple[str, dict[tuple[str, str], MethodRuns], list[tuple[str, str]]] | None
        best = None
        for prof in candidates:
            found: dict[tuple[str, str], MethodRuns] = {}
            missing = []
            for spec in fig.specs(prof, overrides, reading):
                if spec.env.id != env:
                    continue
                runs = load_method_runs(results, spec, seeds)
                if runs is None:
                    missing.append((spec.env.id, spec.arm))
                    continue
                found[(spec.env.id, spec.arm)] = runs
            if best is None or len(found) > len(best[1]):
                best = (prof, found, missing)
            if not missing:
                break
        assert best is not None
        out.profiles[env] = best[0]
        out.runs |= best[1]
        out.missing += best[2]
        if not best[1]:
            empty.append(env)
    if profile is None and empty:
        shared = [out.profiles[e] for e in out.profiles if e not in empty][:1]
        if not shared:  # the store's own profile, where all its finished runs share one
            in_store = {m.profile for m in results.manifests() if m.is_done}
            shared = list(in_store) if len(in_store) == 1 else []
        if shared and shared[0] in PROFILES:
            for env in empty:  # its missing (env, method) pairs are the same at any profile
                out.profiles[env] = shared[0]
    return out


def load_method_runs(
    results: Store, spec: RunSpec, seeds: list[int] | None = None
) -> MethodRuns | None:
    """The finished runs of one spec (by content hash), or None if there are none."""
    ms = results.find_runs(spec, seeds)
    if not ms:
        return None
    frames = []
    dirs = {}
    devices = {}
    for m in sorted(ms, key=lambda m: m.seed):
        assert m.dir is not None
        run_dir = RunDir(m.dir)
        frames.append(run_dir.episodes())
        dirs[m.seed] = run_dir
        gpus = sorted({str(x["gpu"]) for x in m.sessions if x.get("gpu")})
        devices[m.seed] = f"{m.device} ({', '.join(gpus)})" if gpus else m.device
    rows = pd.concat(frames, ignore_index=True)
    is_eval = rows["kind"] == "eval"
    is_final = is_eval & (rows["phase"] == len(build_schedule(spec)))
    return MethodRuns(
        spec=spec,
        seeds=sorted(dirs),
        episodes=rows[~is_eval].reset_index(drop=True),
        run_dirs=dirs,
        evals=rows[is_eval & ~is_final].reset_index(drop=True),
        final_evals=rows[is_final].reset_index(drop=True),
        devices=devices,
    )


def devices_words(runs: Sequence[MethodRuns]) -> str:
    """Which device made each of ``runs``' seeds: "all 10 runs on cpu", or, where they
    differ, the devices of the fewest runs by name ("cuda: maze16/iterative seeds 3, 4;
    cpu: the other 28 runs")."""
    made: dict[str, list[tuple[str, int]]] = {}
    for r in runs:
        for seed in r.seeds:
            made.setdefault(r.devices.get(seed, "?"), []).append((f"{r.env}/{r.method}", seed))
    total = sum(len(v) for v in made.values())
    if len(made) == 1:
        (device,) = made
        return f"all {total} runs on {device}" if total > 1 else f"the run on {device}"
    most = max(made, key=lambda d: (len(made[d]), d == "cpu"))
    parts = []
    for device, keys in sorted(made.items()):
        if device == most:
            continue
        by_run: dict[str, list[int]] = {}
        for run, seed in keys:
            by_run.setdefault(run, []).append(seed)
        named = "; ".join(
            f"{run} seed{'s' if len(s) > 1 else ''} {', '.join(map(str, sorted(s)))}"
            for run, s in sorted(by_run.items())
        )
        parts.append(f"{device}: {named}")
    n = len(made[most])
    parts.append(f"{most}: the other {n} run{'s' if n > 1 else ''}")
    return "; ".join(parts)


def final_eval_scores(runs: MethodRuns) -> np.ndarray:
    """Per seed, the mean raw score of the final evaluation's episodes (NaN: none)."""
    rows = runs.final_evals
    out = []
    for seed in runs.seeds:
        d = rows[rows["seed"] == seed]["return"] if len(rows) else pd.Series(dtype=float)
        out.append(float(d.mean()) if len(d) else np.nan)
    return np.array(out)


def require_complete(fr: FigureRuns) -> None:
    if fr.missing:
        which = ", ".join(f"{e}/{m}" for e, m in fr.missing)
        raise RunFailure(
            f"{fr.figure.id}: no finished runs for {which} at profile {fr.profile}; "
            f"make them with {missing_commands(fr)}"
        )


def missing_commands(fr: FigureRuns) -> str:
    """The command (one per panel profile, if they differ) that makes the missing runs."""
    envs = dict.fromkeys(e for e, _ in fr.missing)
    profiles = {fr.profiles[e] for e in envs}
    if len(profiles) == 1 and len(set(fr.profiles.values())) == 1:
        return f"`{command_for(fr.figure.id, profiles.pop(), reading=fr.reading)}`"
    return " and ".join(
        f"`{command_for(fr.figure.id, fr.profiles[e], env=e, reading=fr.reading)}`" for e in envs
    )


def commands_for_runs(
    pairs: list[tuple[str, str]], profile: str | None, reading_list: list[Reading]
) -> str:
    """ "make them with `practice run FIG --env E --method M ... --seeds 5 --profile P`":
    per environment, the first reward figure that draws all its missing methods (else
    one figure per method)."""
    want: dict[str, list[str]] = {}
    for env, method in pairs:
        want.setdefault(env, []).append(method)
    reward = [f for f in FIGURES.values() if f.kind == "reward"]

    def drawing(env: str, methods: list[str]) -> str | None:
        return next(
            (
                f.id
                for f in reward
                for p in f.panels
                if p.env == env and set(methods) <= set(p.methods)
            ),
            None,
        )

    extra = f" --profile {profile or 'paper'}"
    if len(reading_list) == 1 and reading_list[0].name != DEFAULT_READING:
        extra += f" --reading {reading_list[0].name}"
    cmds = []
    for env, methods in want.items():
        fid = drawing(env, methods)
        groups = [(fid, methods)] if fid else [(drawing(env, [m]), [m]) for m in methods]
        for f, ms in groups:
            if f is not None:
                only = "".join(f" --method {m}" for m in ms)
                cmds.append(f"`practice run {f} --env {env}{only} --seeds 5{extra}`")
    return f"make them with {' and '.join(cmds)}" if cmds else "no figure draws them"


def seed_curves(runs: MethodRuns) -> tuple[np.ndarray, np.ndarray, str]:
    """(grid, matrix, x unit): one row per seed on a common x grid.

    Maze: return of every RL episode, x = episode index (0-based).
    Atari: mean return of the last 100 episodes, x = RL env steps, 200 grid points.
    """
    df = runs.episodes
    if registry.is_grid(runs.env):
        n = int(df["episode"].max()) + 1 if len(df) else 0
        grid = np.arange(n, dtype=float)
        rows = []
        for seed in runs.seeds:
            d = df[df["seed"] == seed].sort_values("episode")
            rows.append(stats.on_grid(d["episode"].to_numpy(), d["return"].to_numpy(), grid))
        return grid, np.array(rows), "episodes"
    end = float(df["env_step"].max()) if len(df) else 0.0
    grid = np.linspace(0.0, end, 200)
    rows = []
    for seed in runs.seeds:
        d = df[df["seed"] == seed].sort_values("episode")
        # drawn from the first game on: the mean of up to the last 100 games (the
        # threshold crossing, per_seed_scores, waits for 100)
        y = stats.moving_average(d["return"].to_numpy(), ATARI_WINDOW, full=False)
        rows.append(stats.on_grid(d["env_step"].to_numpy(), y, grid))
    return grid, np.array(rows), "env steps"


def epsilon_curves(runs: MethodRuns) -> tuple[np.ndarray, np.ndarray]:
    """ε as logged at the end of every episode, against RL env steps."""
    df = runs.episodes
    end = float(df["env_step"].max()) if len(df) else 0.0
    grid = np.linspace(0.0, end, 200)
    rows = []
    for seed in runs.seeds:
        d = df[df["seed"] == seed].sort_values("episode")
        rows.append(stats.on_grid(d["env_step"].to_numpy(), d["epsilon"].to_numpy(), grid))
    return grid, np.array(rows)


@dataclass(frozen=True)
class MethodMetrics:
    """One row of `practice compare`."""

    env: str
    method: str
    seeds: int
    time_to_threshold: stats.TimeToThreshold  # episodes (maze) or env steps (Atari)
    time_unit: str
    final_mean: float  # mean over seeds of the final performance
    final_low: float
    final_high: float
    auc: float  # mean over seeds of the mean return over the whole run
    iqm_final: float
    poi: float  # P(this method's final > the first method's final)
    poi_low: float
    poi_high: float
    env_interactions: float  # mean over seeds, total
    env_steps: float  # mean over seeds, RL only
    reading: str = "literal"
    # Time until a greedy evaluation (kind eval) first scores the threshold, when the
    # runs have evaluations (eval.every_episodes > 0); None otherwise.
    eval_time_to_threshold: stats.TimeToThreshold | None = None
    # Secondary (judges no claim): the time from which the moving average stays at or
    # above the threshold to the end of the run ("not reached" for a seed ending below).
    stay_time: stats.TimeToThreshold | None = None


def per_seed_scores(runs: MethodRuns, threshold: float) -> dict[str, np.ndarray]:
    """Per-seed time to threshold, final performance, AUC, interactions."""
    times, stays, finals, aucs, inter, steps = [], [], [], [], [], []
    maze = registry.is_grid(runs.env)
    for seed in runs.seeds:
        d = runs.episodes[runs.episodes["seed"] == seed].sort_values("episode")
        ret = d["return"].to_numpy(dtype=float)
        if maze:
            smooth = stats.moving_average(ret, MAZE_THRESHOLD_WINDOW)
            times.append(stats.first_crossing(d["episode"].to_numpy() + 1, smooth, threshold))
            stays.append(stats.first_stay(d["episode"].to_numpy() + 1, smooth, threshold))
            tail = max(1, round(0.1 * len(ret)))  # the last 10% of the budget
            finals.append(float(ret[-tail:].mean()) if len(ret) else np.nan)
        else:
            smooth = stats.moving_average(ret, ATARI_WINDOW)
            times.append(stats.first_crossing(d["env_step"].to_numpy(), smooth, threshold))
            stays.append(stats.first_stay(d["env_step"].to_numpy(), smooth, threshold))
            finals.append(float(ret[-ATARI_WINDOW:].mean()) if len(ret) else np.nan)
        aucs.append(float(ret.mean()) if len(ret) else np.nan)
        inter.append(float(d["env_interactions"].max()) if len(d) else np.nan)
        steps.append(float(d["env_step"].max()) if len(d) else np.nan)
    out = {
        "time": np.array(times),
        "stay": np.array(stays),
        "final": np.array(finals),
        "auc": np.array(aucs),
        "interactions": np.array(inter),
        "steps": np.array(steps),
    }
    if len(runs.evals):
        out["eval_time"] = eval_times(runs, threshold)
    return out


def eval_times(runs: MethodRuns, threshold: float) -> np.ndarray:
    """Per seed, the RL episodes (maze) or RL env steps (Atari) before the first greedy
    evaluation whose mean return over its episodes reaches the threshold (inf: never)."""
    x = "episode" if registry.is_grid(runs.env) else "env_step"
    out = []
    for seed in runs.seeds:
        d = runs.evals[runs.evals["seed"] == seed]
        per_point = d.groupby(x, sort=True)["return"].mean()
        out.append(
            stats.first_crossing(per_point.index.to_numpy(), per_point.to_numpy(), threshold)
        )
    return np.array(out)


def compare_methods(method_runs: list[MethodRuns], threshold: float) -> list[MethodMetrics]:
    """Metrics per method; probability of improvement is against the first one."""
    scores = [per_seed_scores(r, threshold) for r in method_runs]
    first = scores[0]["final"]
    out = []
    for r, s in zip(method_runs, scores, strict=True):
        lo, hi = stats.bootstrap_ci(s["final"])
        poi = stats.probability_of_improvement(s["final"], first)
        plo, phi = stats.probability_of_improvement_ci(s["final"], first)
        out.append(
            MethodMetrics(
                env=r.env,
                method=r.method,
                seeds=len(r.seeds),
                time_to_threshold=stats.time_to_threshold(s["time"]),
                time_unit=registry.info(r.env).x_unit,
                final_mean=float(np.nanmean(s["final"])),
                final_low=lo,
                final_high=hi,
                auc=float(np.nanmean(s["auc"])),
                iqm_final=stats.iqm(s["final"]),
                poi=poi,
                poi_low=plo,
                poi_high=phi,
                env_interactions=float(np.nanmean(s["interactions"])),
                env_steps=float(np.nanmean(s["steps"])),
                reading=r.reading,
                eval_time_to_threshold=(
                    stats.time_to_threshold(s["eval_time"]) if "eval_time" in s else None
                ),
                stay_time=stats.time_to_threshold(s["stay"]),
            )
        )
    return out
