"""Benchmarks that print figures (``practice bench ...``); never timed in tests."""

from __future__ import annotations

import platform
import time
from typing import Any

import numpy as np
import torch


def _rss_bytes() -> int:
    """Current resident set size of this process (Linux /proc; else peak RSS)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        import os

        return pages * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return _peak_rss_bytes()


def _peak_rss_bytes() -> int:
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak) * (1 if platform.system() == "Darwin" else 1024)


def machine() -> dict[str, Any]:
    return {
        "cpu": platform.processor() or platform.machine(),
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }


def bench_replay(env_id: str, capacity: int, batch_size: int = 64, seconds: float = 3.0) -> dict:
    """Fill a replay with ``capacity`` real preprocessed transitions (random actions),
    then time minibatch sampling. Resident memory is measured around the fill."""
    from practicecli.config import ATARI_ENVS, resolve
    from practicecli.engine import game_over, make_env
    from practicecli.replay import ReplayMemory

    spec = resolve(env_id, "base", "paper")
    env = make_env(spec)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    n_actions = int(env.action_space.n)  # type: ignore[attr-defined]
    shape = tuple(env.observation_space.shape or ())
    rss0 = _rss_bytes()
    mem = ReplayMemory.for_observations(capacity, shape, env_id in ATARI_ENVS)
    t0 = time.perf_counter()
    env_time = 0.0
    games = 0
    while len(mem) < capacity:
        a = int(rng.integers(n_actions))
        e0 = time.perf_counter()
        nxt, r, term, trunc, info = env.step(a)
        env_time += time.perf_counter() - e0
        over = game_over(term, trunc, info)
        mem.add(obs, a, float(r), nxt, bool(term), bool(trunc), over)
        if over:
            games += 1
            e0 = time.perf_counter()
            obs, _ = env.reset()
            env_time += time.perf_counter() - e0
        else:
            obs = nxt
    fill_s = time.perf_counter() - t0
    rss1 = _rss_bytes()
    n = 0
    t0 = time.perf_counter()
    srng = np.random.default_rng(1)
    while time.perf_counter() - t0 < seconds:
        mem.sample(batch_size, srng)
        n += 1
    sample_s = time.perf_counter() - t0
    return {
        "bench": "replay",
        "env": env_id,
        "capacity": capacity,
        "transitions": len(mem),
        "games": games,
        "bytes_per_transition": round((rss1 - rss0) / capacity, 1),
        "bytes_per_slot_allocated": mem.bytes_per_slot(),
        "allocated_bytes": mem.nbytes,
        "rss_before_bytes": rss0,
        "rss_after_fill_bytes": rss1,
        "peak_rss_bytes": _peak_rss_bytes(),
        "fill_transitions_per_s": round(capacity / fill_s, 1),
        "fill_s": round(fill_s, 2),
        "env_share_of_fill": round(env_time / fill_s, 3),
        "sample_batch_size": batch_size,
        "sample_batches_per_s": round(n / sample_s, 1),
        "sample_transitions_per_s": round(n * batch_size / sample_s, 1),
        "machine": machine(),
    }


def _practice_steps(eng: Any, n: int, rng: np.random.Generator) -> None:
    """``n`` practice updates of an engine (sample, loss, backward, Adam)."""
    mem, opt = eng.practice_memory, eng.practice_opt
    for _ in range(n):
        loss = eng.practice_loss(mem.sample(eng.spec.practice.batch_size, rng))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()


def bench_practice(
    env_ids: list[str], device: torch.device, precision: str, steps: int = 5
) -> list[dict]:
    """Practice updates per second (Adam, the literal head of SPEC.md) per environment:
    the full head beside the taken-action slice, and the max difference between them."""
    import tempfile
    from pathlib import Path

    from practicecli.config import resolve
    from practicecli.engine import Engine
    from practicecli.methods import Collect

    out = []
    for env_id in env_ids:
        specs = {
            head: resolve(
                env_id, "one-step", "smoke", {"precision": precision, "practice.head": head}
            )
            for head in ("taken", "full")
        }
        row: dict[str, Any] = {"bench": "practice", "env": env_id, "precision": precision}
        with tempfile.TemporaryDirectory() as tmp:
            eng = Engine(specs["taken"], 0, Path(tmp) / "run", device)
            net, mem = eng.practice_net, eng.practice_memory
            assert net is not None and mem is not None
            eng._collect(Collect(200))
            head = net.practice_head
            row["batch_size"] = eng.spec.practice.batch_size
            row["head_parameters"] = head.weight.numel() + head.bias.numel()
            row["head_outputs_per_action"] = int(np.prod(head.state_shape))
            batch = mem.sample(eng.spec.practice.batch_size, np.random.default_rng(0))
            losses, grads = {}, {}
            for mode, spec in specs.items():  # same weights, same batch
                eng.spec = spec
                net.zero_grad(set_to_none=True)
                loss = eng.practice_loss(batch)
                loss.backward()
                losses[mode] = float(loss.detach())
                grads[mode] = [
                    p.grad.detach().clone() for p in net.parameters() if p.grad is not None
                ]
            row["max_loss_diff"] = abs(losses["taken"] - losses["full"])
            row["max_grad_diff"] = max(
                float((a - b).abs().max())
                for a, b in zip(grads["taken"], grads["full"], strict=True)
            )
            del grads
            for mode, spec in specs.items():
                eng.spec = spec
                rng = np.random.default_rng(0)
                _practice_steps(eng, 1, rng)  # warm-up
                if device.type == "cuda":
                    torch.cuda.synchronize()
                t0 = time.perf_counter()
                _practice_steps(eng, steps, rng)
                if device.type == "cuda":
                    torch.cuda.synchronize()
                row[f"{mode}_updates_per_s"] = round(steps / (time.perf_counter() - t0), 2)
            row["speedup"] = round(row["taken_updates_per_s"] / row["full_updates_per_s"], 2)
            row["peak_rss_bytes"] = _peak_rss_bytes()
            if device.type == "cuda":
                row["peak_cuda_bytes"] = torch.cuda.max_memory_allocated()
        out.append(row)
    return out


class _StepClock:
    """A reporter that notes when RL training reaches ``mark`` env steps."""

    def __init__(self, mark: int) -> None:
        self.mark = mark
        self.steps = 0
        self.t_mark: float | None = None
        self.rl = False

    def phase_started(self, index: int, count: int, name: str, total: int, unit: str) -> None:
        self.rl = name.startswith("train")

    def advance(self, amount: int = 1) -> None:
        if self.rl:
            self.steps += amount
            if self.steps == self.mark:
                self.t_mark = time.perf_counter()

    def episode_done(self, row: dict[str, Any]) -> None:
        pass

    def note(self, message: str) -> None:
        pass


def bench_throughput(
    env_id: str, steps: int, device: torch.device, precision: str, replay: int = 100_000
) -> dict:
    """Env steps per second of real base-DQN training at the paper settings (Atari:
    Table 5.2 with a smaller replay), measured after learning starts."""
    import tempfile
    from pathlib import Path

    from practicecli.config import ATARI_ENVS, resolve
    from practicecli.engine import Engine

    atari = env_id in ATARI_ENVS
    overrides = {"precision": precision}
    if atari:
        overrides |= {"schedule.rl_budget": str(steps), "dqn.replay_capacity": str(replay)}
    spec = resolve(env_id, "base", "paper", overrides)
    mark = spec.dqn.learning_starts if atari else 0
    clock = _StepClock(mark)
    with tempfile.TemporaryDirectory() as tmp:
        eng = Engine(spec, 0, Path(tmp) / "run", device, clock)
        t0 = time.perf_counter()
        if mark == 0:
            clock.t_mark = t0
        result = eng.run()
        if device.type == "cuda":
            torch.cuda.synchronize()
        t1 = time.perf_counter()
    assert clock.t_mark is not None
    after = result.env_steps - mark
    return {
        "bench": "throughput",
        "env": env_id,
        "device": str(device),
        "precision": precision,
        "env_steps": result.env_steps,
        "episodes": result.episodes,
        "learning_starts": mark,
        "sps_after_learning_starts": round(after / (t1 - clock.t_mark), 1),
        "sps_overall": round(result.env_steps / (t1 - t0), 1),
        "wall_s": round(t1 - t0, 1),
        "machine": machine(),
    }
