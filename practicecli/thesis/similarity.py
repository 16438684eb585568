"""How alike two networks' conv-3 activations are (Fig. 6.1, 6.2; claim 7).

Claim 7: "the activations are identical mostly, except for a few filters" between the
practice network after its initial practice and the Q network after RL training. The
Q network's conv layers were copied from the practice network, so filter i of one is
compared with filter i of the other:

- states: the maze's whole observation set (the agent on every free cell); on Atari a
  batch of states from random play;
- each filter's mean map over those states is subtracted before correlating, so the
  static background (walls, goal) that every state shares does not dominate;
- a filter dead (all zeros) in both networks is excluded and counted, not scored as
  identical; dead in one network only, it scores 0;
- every seed is pooled; the reference is how much RL training moves a network that
  never practised: base DQN's conv-3 at initialisation against after RL training;
- linear CKA per layer is shown beside an untrained baseline. For one-step the dense
  layer is never transferred, so its low similarity there holds by construction;
- beside them, how many conv-2 and conv-3 filters are dead at each stage (``DEAD_STAGES``:
  the practice network before and after practice, the Q network after RL; base DQN at
  initialisation and after RL): practice can kill filters that the Q network then
  inherits with the transfer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from practicecli.envs import registry
from practicecli.errors import RunFailure
from practicecli.results import files, store
from practicecli.specs.config import RunSpec

SAME_CORR = 0.9  # a conv-3 filter whose activations correlate this much: "identical"
ATARI_STATES = 256  # states of random play on Atari
DEAD_LAYERS = ("conv3", "conv2")
# The stages whose dead filters are counted: (name, snapshot, network); the practice
# network's start is the run's own initial snapshot; base DQN's two are the reference's.
DEAD_STAGES = (
    ("practice network, untrained", "initial", "practice"),
    ("after practice", "after_initial_practice", "practice"),
    ("Q network after RL", "final", "q"),
)
BASE_STAGES = (("base DQN at initialisation", "initial", "q"), ("base DQN after RL", "final", "q"))


def linear_cka(x: np.ndarray, y: np.ndarray) -> float:
    """Linear centred kernel alignment of two (n, features) activation matrices
    (Kornblith et al., 2019): 1 for representations equal up to rotation and scale."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    x = x - x.mean(axis=0, keepdims=True)
    y = y - y.mean(axis=0, keepdims=True)
    # ||Y'X||_F^2 = <XX', YY'>_F and ||X'X||_F = ||XX'||_F: the n x n Gram matrices
    # give the same value as the feature-space form at a fraction of the cost when the
    # features (12,800 for conv 1) far outnumber the states (256).
    kx, ky = x @ x.T, y @ y.T
    num = float((kx * ky).sum())
    den = float(np.linalg.norm(kx, "fro") * np.linalg.norm(ky, "fro"))
    return num / den if den > 0 else float("nan")


def filter_dissimilarity(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """1 - Pearson correlation of each filter's map for one state, (filters, h, w) each.
    A map constant in one network and not the other counts as 1 (fully different); a
    filter dead in both is NaN (nothing to compare)."""
    fa = a.reshape(a.shape[0], -1)
    fb = b.reshape(b.shape[0], -1)
    fa = fa - fa.mean(axis=1, keepdims=True)
    fb = fb - fb.mean(axis=1, keepdims=True)
    na, nb = np.linalg.norm(fa, axis=1), np.linalg.norm(fb, axis=1)
    out = np.ones(a.shape[0])
    both = (na > 0) & (nb > 0)
    out[both] = 1.0 - (fa[both] * fb[both]).sum(axis=1) / (na[both] * nb[both])
    dead = (np.abs(a).reshape(a.shape[0], -1).max(axis=1) == 0) & (
        np.abs(b).reshape(b.shape[0], -1).max(axis=1) == 0
    )
    out[dead] = np.nan
    return out


def filter_correlation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per filter, the Pearson correlation of its activations in two networks over a
    batch of states, (states, filters, h, w) each, after subtracting the filter's mean
    map over the states in each network. Unrelated networks give about 0; a filter
    whose activations vary in one network and not the other gives 0; a filter dead
    (all zeros) in both gives NaN: excluded, not identical."""
    ca = a - a.mean(axis=0, keepdims=True)
    cb = b - b.mean(axis=0, keepdims=True)
    fa = np.moveaxis(ca, 1, 0).reshape(a.shape[1], -1)
    fb = np.moveaxis(cb, 1, 0).reshape(b.shape[1], -1)
    na, nb = np.linalg.norm(fa, axis=1), np.linalg.norm(fb, axis=1)
    out = np.zeros(a.shape[1])
    both = (na > 0) & (nb > 0)
    out[both] = (fa[both] * fb[both]).sum(axis=1) / (na[both] * nb[both])
    out[dead_filters(a) & dead_filters(b)] = np.nan
    return out


def dead_filters(a: np.ndarray) -> np.ndarray:
    """Per filter of (states, filters, h, w) activations: all zeros over the states."""
    return np.moveaxis(a, 1, 0).reshape(a.shape[1], -1).max(axis=1) == 0


def states_of(spec: RunSpec, seed: int) -> np.ndarray:
    """The observations compared, uint8 as the env gives them: on the maze, the agent on
    every cell that is not a wall (the whole observation set); on Atari, random play."""
    if registry.info(spec.env.id).is_grid:
        from practicecli.envs.maze import render_layout

        layout = registry.layout_of(spec)
        cells = [
            (r, c)
            for r in range(layout.size)
            for c in range(layout.size)
            if not layout.is_wall(r, c)
        ]
        return np.stack([render_layout(layout, agent=cell) for cell in cells])
    env = registry.make_env(spec)
    obs, _ = env.reset(seed=seed)
    states = [np.asarray(obs)]
    rng = np.random.default_rng(seed)
    while len(states) < ATARI_STATES:
        obs, _, term, trunc, _ = env.step(int(rng.integers(env.action_space.n)))  # type: ignore[attr-defined]
        states.append(np.asarray(obs))
        if term or trunc:
            obs, _ = env.reset()
            states.append(np.asarray(obs))
    env.close()
    return np.stack(states[:ATARI_STATES])


def _features(weights: dict[str, Any] | None, x: Any, seed: int) -> dict[str, np.ndarray]:
    """Activations of every layer a torso's weights hold (banked snapshots keep the conv
    layers only: bank.py); ``None`` is an untrained torso drawn with ``seed``."""
    import torch

    from practicecli.agent.networks import Torso

    c, h, w = x.shape[1:]
    torch.manual_seed(seed)
    torso = Torso(c, h, w)
    if weights is not None:
        torso.load_state_dict(weights, strict=False)
    with torch.no_grad():
        feats = {k: v.numpy() for k, v in torso.features(x).items()}
    if weights is not None and "fc.weight" not in weights:
        feats.pop("fc")
    return feats


def _load(run_dir: store.RunDir, name: str) -> dict[str, Any]:

    path = run_dir.snapshot_path(name)
    if not path.exists():
        raise RunFailure(f"{run_dir.path}: snapshot {path.name} is missing (rerun the run)")
    return files.load_snapshot(path)


def _input(states: np.ndarray, spec: RunSpec) -> Any:
    """uint8 observations as the networks' (B, C, H, W) float input in [0, 1]."""
    import torch

    x = torch.from_numpy(states).float() / 255.0
    return x if registry.info(spec.env.id).channels_first else x.permute(0, 3, 1, 2)


@dataclass
class SeedSimilarity:
    """One seed: practice network after practice vs the Q network after RL training."""

    seed: int
    conv3_correlation: np.ndarray  # (64,), NaN for filters dead in both networks
    cka: dict[str, float]  # layer -> linear CKA, practice vs trained
    cka_untrained: dict[str, float]  # layer -> practice vs an untrained torso
    practice_maps: np.ndarray  # (64, h, w): conv-3 of the first state, practice network
    trained_maps: np.ndarray  # (64, h, w): the same in the Q network after RL
    dead_one: int = 0  # conv-3 filters dead in one network only (they score 0)
    # stage (DEAD_STAGES, then BASE_STAGES where the reference has them) -> layer -> how
    # many of its filters are dead over the states; a stage whose snapshot is missing
    # (runs banked before initial snapshots were kept) is left out
    dead_at: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def dead(self) -> int:
        return int(np.isnan(self.conv3_correlation).sum())

    @property
    def share_same(self) -> float:
        """Share of the live filters whose correlation is at least SAME_CORR."""
        live = self.conv3_correlation[~np.isnan(self.conv3_correlation)]
        return float(np.mean(live >= SAME_CORR)) if len(live) else float("nan")


def seed_similarity(run_dir: store.RunDir, spec: RunSpec, seed: int) -> SeedSimilarity:
    first = _load(run_dir, "after_initial_practice")
    final = _load(run_dir, "final")
    if "practice" not in first:
        raise RunFailure(f"{run_dir.path}: no practice network in the snapshot (a base run?)")
    states = states_of(spec, seed)
    x = _input(states, spec)
    nets = {
        "practice": _features(first["practice"], x, seed),
        "trained": _features(final["q"], x, seed),
        "untrained": _features(None, x, seed),
    }
    layers = [k for k in nets["practice"] if k in nets["trained"]]

    def cka(other: str) -> dict[str, float]:
        n = len(states)
        return {
            k: linear_cka(nets["practice"][k].reshape(n, -1), nets[other][k].reshape(n, -1))
            for k in layers
        }

    a, b = nets["practice"]["conv3"], nets["trained"]["conv3"]
    snaps = {"after_initial_practice": first, "final": final}
    if run_dir.snapshot_path("initial").exists():
        snaps["initial"] = _load(run_dir, "initial")
    return SeedSimilarity(
        seed=seed,
        conv3_correlation=filter_correlation(a, b),
        dead_one=int((dead_filters(a) ^ dead_filters(b)).sum()),
        cka=cka("trained"),
        cka_untrained=cka("untrained"),
        practice_maps=nets["practice"]["conv3"][0],
        trained_maps=nets["trained"]["conv3"][0],
        dead_at=dead_counts(DEAD_STAGES, snaps, x, seed),
    )


def dead_counts(
    stages: tuple[tuple[str, str, str], ...], snaps: dict[str, dict[str, Any]], x: Any, seed: int
) -> dict[str, dict[str, int]]:
    """Stage -> layer (``DEAD_LAYERS``) -> its filters dead over the states ``x``, for each
    stage whose snapshot and network ``snaps`` holds."""
    out = {}
    for name, snap, net in stages:
        weights = snaps.get(snap, {}).get(net)
        if weights is not None:
            feats = _features(weights, x, seed)
            out[name] = {k: int(dead_filters(feats[k]).sum()) for k in DEAD_LAYERS}
    return out


def reference_correlation(run_dir: store.RunDir, spec: RunSpec, seed: int) -> np.ndarray:
    """Base DQN: conv-3 at initialisation against after RL training (how much RL training
    moves conv-3 when nothing was practised), per filter, NaN for dead in both."""
    return reference_of(run_dir, spec, seed)[0]


def reference_of(
    run_dir: store.RunDir, spec: RunSpec, seed: int
) -> tuple[np.ndarray, dict[str, dict[str, int]]]:
    """``reference_correlation`` and base DQN's dead filters at its two stages
    (``BASE_STAGES``)."""
    x = _input(states_of(spec, seed), spec)
    snaps = {"initial": _load(run_dir, "initial"), "final": _load(run_dir, "final")}
    init = _features(snaps["initial"]["q"], x, seed)["conv3"]
    trained = _features(snaps["final"]["q"], x, seed)["conv3"]
    return filter_correlation(init, trained), dead_counts(BASE_STAGES, snaps, x, seed)


@dataclass
class Pooled:
    """Every seed of one environment, pooled."""

    seeds: list[SeedSimilarity]
    reference: dict[int, np.ndarray] = field(default_factory=dict)  # seed -> base corr
    reference_missing: str = ""  # why there is no reference, if there is none

    @property
    def shares(self) -> np.ndarray:
        return np.array([s.share_same for s in self.seeds])

    @property
    def correlations(self) -> np.ndarray:
        """Every live (seed, filter) correlation."""
        allc = np.concatenate([s.conv3_correlation for s in self.seeds])
        return allc[~np.isnan(allc)]

    @property
    def dead(self) -> int:
        return sum(s.dead for s in self.seeds)

    @property
    def dead_one(self) -> int:
        return sum(s.dead_one for s in self.seeds)

    def dead_medians(self, layer: str = "conv3") -> dict[str, float]:
        """Stage -> the median over seeds of ``layer``'s dead filters, for the stages
        every seed has counts of (``SeedSimilarity.dead_at``), in DEAD_STAGES order."""
        order = [name for name, _, _ in (*DEAD_STAGES, *BASE_STAGES)]
        return {
            k: float(np.median([s.dead_at[k][layer] for s in self.seeds]))
            for k in order
            if self.seeds and all(k in s.dead_at for s in self.seeds)
        }

    def dead_words(self) -> str:
        """The report's clause on ``dead_medians`` ("" where no stage has counts)."""
        dead = self.dead_medians()
        if not dead:
            return ""
        words = ", ".join(f"{k} {v:g}" for k, v in dead.items())
        return f"; dead conv-3 filters of 64, median over seeds: {words}"

    def reference_share(self) -> float:
        if not self.reference:
            return float("nan")
        allc = np.concatenate(list(self.reference.values()))
        live = allc[~np.isnan(allc)]
        return float(np.mean(live >= SAME_CORR)) if len(live) else float("nan")


def pool(one_step: Any, base: Any | None) -> Pooled:
    """Every one-step seed of ``one_step`` (analysis.MethodRuns), with base DQN's
    init-vs-trained reference from ``base`` for the same seeds where it has them."""
    seeds = [seed_similarity(one_step.run_dirs[s], one_step.spec, s) for s in one_step.seeds]
    out = Pooled(seeds)
    if base is None:
        out.reference_missing = "no finished base runs"
        return out
    for one, s in zip(seeds, one_step.seeds, strict=True):
        if s not in base.run_dirs:
            continue
        try:
            out.reference[s], dead = reference_of(base.run_dirs[s], base.spec, s)
            one.dead_at.update(dead)
        except RunFailure:
            out.reference_missing = "base runs made before initial snapshots were kept"
    if not out.reference and not out.reference_missing:
        out.reference_missing = "no base run of the same seeds"
    return out
