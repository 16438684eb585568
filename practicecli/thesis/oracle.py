"""The oracle line: what the optimal policy earns under a reading's exploration.

DQN's maze curves are *training* returns: every action is ε-greedy. Even an agent
that knew the shortest path from every cell would lose return to its random actions,
so a curve cannot rise faster than ε falls. The oracle is that agent: the
breadth-first-search policy of the layout, acting ε-greedily under the spec's schedule
with the spec's episode cap, simulated by seeded Monte Carlo over independent
replicates (with a per-step ε each replicate's own steps advance its clock). Its
expected return per episode is the ceiling every method's curve is drawn against: no
method's expected curve rises faster, so the episode at which the expected curve's
10-episode mean reaches the threshold is where a method's expected curve can reach it
first. A single run's own 10-episode mean is noisy and crosses sooner than its
expectation does (a first passage comes early when the noise is up), so the oracle also
gives the distribution over replicates, each one run of the optimal policy, of the
episode at which that run's own mean first reaches the threshold: the yardstick for a
seed's "episodes to threshold".
"""

from __future__ import annotations

import collections
import functools
from dataclasses import dataclass

import numpy as np

from practicecli.agent.schedules import epsilon_array
from practicecli.envs import registry
from practicecli.envs.maze import (
    ACTION_DELTAS,
    BUMP_REWARD,
    GOAL_REWARD,
    MOVE_REWARD,
    MazeLayout,
)
from practicecli.errors import UsageError
from practicecli.results import stats
from practicecli.specs.config import RunSpec

REPLICATES = 1_000  # Monte Carlo runs per point
SEED = 0
WINDOW = 10  # the maze's moving average (analysis.MAZE_THRESHOLD_WINDOW)


def optimal_actions(layout: MazeLayout) -> np.ndarray:
    """(N, N) action of a shortest path from each cell (-1 on walls, the goal, and cells
    that cannot reach it): BFS outward from the goal, then a step that lowers the distance."""
    n = layout.size
    dist = np.full((n, n), -1, dtype=np.int64)
    dist[layout.goal] = 0
    queue = collections.deque([layout.goal])
    while queue:
        r, c = queue.popleft()
        for dr, dc in ACTION_DELTAS:
            rr, cc = r + dr, c + dc
            if 0 <= rr < n and 0 <= cc < n and not layout.is_wall(rr, cc) and dist[rr, cc] < 0:
                dist[rr, cc] = dist[r, c] + 1
                queue.append((rr, cc))
    best = np.full((n, n), -1, dtype=np.int64)
    for r in range(n):
        for c in range(n):
            if dist[r, c] <= 0:
                continue
            for a, (dr, dc) in enumerate(ACTION_DELTAS):
                rr, cc = r + dr, c + dc
                if 0 <= rr < n and 0 <= cc < n and dist[rr, cc] == dist[r, c] - 1:
                    best[r, c] = a
                    break
    return best


def simulate(
    layout: MazeLayout,
    spec: RunSpec,
    episodes: int,
    replicates: int = REPLICATES,
    seed: int = SEED,
) -> np.ndarray:
    """(episodes, replicates) training returns of the ε-greedy optimal policy."""
    n = layout.size
    walls = np.array(layout.walls, dtype=bool)
    best = optimal_actions(layout)
    dr = np.array([d[0] for d in ACTION_DELTAS])
    dc = np.array([d[1] for d in ACTION_DELTAS])
    cap = spec.env.max_episode_steps
    eps_cfg = spec.dqn.epsilon
    rng = np.random.default_rng(seed)
    steps = np.zeros(replicates, dtype=np.int64)  # RL env steps so far, per replicate
    out = np.zeros((episodes, replicates))
    (sr, sc), (gr, gc) = layout.start, layout.goal
    for ep in range(episodes):
        r = np.full(replicates, sr)
        c = np.full(replicates, sc)
        ret = np.zeros(replicates)
        idx = np.arange(replicates)  # replicates still in the episode
        for _ in range(cap):
            if idx.size == 0:
                break
            eps = epsilon_array(eps_cfg, ep, steps[idx])
            explore = rng.random(idx.size) < eps
            a = np.where(explore, rng.integers(0, 4, idx.size), best[r[idx], c[idx]])
            nr, nc = r[idx] + dr[a], c[idx] + dc[a]
            inside = (nr >= 0) & (nr < n) & (nc >= 0) & (nc < n)
            ok = inside & ~walls[np.clip(nr, 0, n - 1), np.clip(nc, 0, n - 1)]
            r[idx] = np.where(ok, nr, r[idx])
            c[idx] = np.where(ok, nc, c[idx])
            goal = ok & (nr == gr) & (nc == gc)
            ret[idx] += np.where(ok, np.where(goal, GOAL_REWARD, MOVE_REWARD), BUMP_REWARD)
            steps[idx] += 1
            idx = idx[~goal]
        out[ep] = ret
    return out


@dataclass(frozen=True)
class OracleCurve:
    """The optimal policy's expected training return under one spec's ε and cap."""

    env: str
    reading: str
    profile: str
    expected_return: np.ndarray  # per RL episode, mean over replicates
    replicates: int
    cap: int  # moves per episode
    threshold: float
    first_threshold_episode: int | None  # episodes until the 10-episode mean >= threshold
    shortest_path: int
    best_return: float
    # (median, 2.5%, 97.5%) over replicates of the episode at which one run's own
    # 10-episode mean first reaches the threshold; inf where not reached in the budget
    first_passage: tuple[float, float, float] = (np.inf, np.inf, np.inf)

    def as_json(self) -> dict[str, object]:
        return {
            "env": self.env,
            "reading": self.reading,
            "profile": self.profile,
            "episodes": len(self.expected_return),
            "replicates": self.replicates,
            "cap": self.cap,
            "threshold": self.threshold,
            "shortest_path": self.shortest_path,
            "best_return": self.best_return,
            "first_threshold_episode": self.first_threshold_episode,
            "first_passage_episode": dict(
                zip(
                    ("median", "low", "high"),
                    [None if np.isinf(v) else int(v) for v in self.first_passage],
                    strict=True,
                )
            ),
            "expected_return": [round(float(v), 4) for v in self.expected_return],
        }


def first_threshold_episode(expected: np.ndarray, threshold: float) -> int | None:
    """Episodes until the 10-episode moving average (full windows) first reaches the
    threshold, counted from 1; None if it never does within the budget."""
    smooth = stats.moving_average(expected, WINDOW)
    hit = stats.first_crossing(np.arange(1, len(expected) + 1), smooth, threshold)
    return None if np.isinf(hit) else int(hit)


def first_passage(returns: np.ndarray, threshold: float) -> np.ndarray:
    """Per replicate (column of an (episodes, replicates) array of returns): the episode,
    counted from 1, at which its own 10-episode moving average (full windows) first
    reaches the threshold; inf where it never does within the episodes given."""
    returns = np.asarray(returns, dtype=float)
    episodes = len(returns)
    if episodes < WINDOW:
        return np.full(returns.shape[1], np.inf)
    c = np.cumsum(np.vstack([np.zeros((1, returns.shape[1])), returns]), axis=0)
    smooth = (c[WINDOW:] - c[:-WINDOW]) / WINDOW  # row i: the mean of episodes i+1..i+10
    hit = smooth >= threshold
    return np.where(hit.any(axis=0), hit.argmax(axis=0) + WINDOW, np.inf)


def passage_summary(first: np.ndarray) -> tuple[float, float, float]:
    """(median, 2.5%, 97.5%) of first-passage episodes, inf counted as later than any
    episode (quantiles taken as sample values, so a never-reached share shows as inf)."""
    q = np.quantile(np.asarray(first, dtype=float), [0.5, 0.025, 0.975], method="inverted_cdf")
    return (float(q[0]), float(q[1]), float(q[2]))


def passage_cells(summary: tuple[float, float, float], never: str = "never") -> list[str]:
    """The (median, 2.5%, 97.5%) of a first passage as table cells: '119', ... (inf: never)."""
    return [never if np.isinf(v) else f"{v:.0f}" for v in summary]


def describe_passage(summary: tuple[float, float, float]) -> str:
    """'a median of 119 episodes [95% of runs: 101-136]' ('not reached' for inf)."""
    median, low, high = passage_cells(summary, "not reached")
    return f"a median of {median} episodes [95% of runs: {low}-{high}]"


@functools.lru_cache(maxsize=64)
def oracle_for(
    spec: RunSpec, threshold: float = 0.0, replicates: int = REPLICATES, seed: int = SEED
) -> OracleCurve:
    """The oracle of a maze spec over its RL budget in episodes (cached per spec: a
    report or a figure asks for the same one more than once)."""
    if not registry.is_grid(spec.env.id):
        raise UsageError(f"the oracle is for the maze (valid: {', '.join(registry.grids())})")
    if spec.schedule.budget_unit != "episodes":
        raise UsageError("the oracle needs an RL budget in episodes (schedule.budget_unit)")
    e = spec.env
    layout = registry.layout_of(spec)
    returns = simulate(layout, spec, spec.schedule.rl_budget, replicates, seed)
    expected = returns.mean(axis=1)
    moves = layout.shortest_path()
    best = layout.best_return()
    assert moves is not None and best is not None  # layouts are checked to be solvable
    return OracleCurve(
        env=e.id,
        reading=spec.reading,
        profile=spec.profile,
        expected_return=expected,
        replicates=replicates,
        cap=e.max_episode_steps,
        threshold=threshold,
        first_threshold_episode=first_threshold_episode(expected, threshold),
        shortest_path=moves,
        best_return=best,
        first_passage=passage_summary(first_passage(returns, threshold)),
    )
