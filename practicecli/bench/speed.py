"""How fast each hot path runs (``practice bench replay|practice|throughput``): replay
sampling, practice updates and real training steps, each with the machine it ran on.
Benchmarks print figures; nothing here is timed in tests."""

from __future__ import annotations

import platform
import time
from typing import Any

import numpy as np
import torch

from practicecli.envs import registry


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
    """What a figure was measured on: CPU model and the flags that change kernel speed
    (AVX2, AVX-512, AVX-512 bf16, AMX), cores, threads, torch, GPU, and the date."""
    import os

    from practicecli.results.provenance import cpu_info

    model, flags = cpu_info()

    return {
        "cpu": model,
        "avx2": "avx2" in flags,
        "avx512": "avx512f" in flags,
        "avx512_bf16": "avx512_bf16" in flags,
        "amx": "amx_tile" in flags,
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
        "date": time.strftime("%Y-%m-%d"),
    }


def bench_replay(env_id: str, capacity: int, batch_size: int = 64, seconds: float = 3.0) -> dict:
    """Fill a replay with ``capacity`` real preprocessed transitions (random actions),
    then time minibatch sampling. Resident memory is measured around the fill."""
    from practicecli.agent.replay import ReplayMemory
    from practicecli.envs.registry import game_over, make_env
    from practicecli.specs.profiles import resolve

    spec = resolve(env_id, "base", "paper")
    env = make_env(spec)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    n_actions = int(env.action_space.n)  # type: ignore[attr-defined]
    shape = tuple(env.observation_space.shape or ())
    rss0 = _rss_bytes()
    mem = ReplayMemory.for_observations(capacity, shape, registry.info(env_id).channels_first)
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


def _practice_steps(eng: Any, opt: torch.optim.Optimizer, n: int, rng: np.random.Generator) -> None:
    """``n`` practice updates of an engine (sample, loss, backward, Adam)."""
    mem = eng.learner.practice_memory
    for _ in range(n):
        loss = eng.learner.practice_loss(mem.sample(eng.spec.practice.batch_size, rng))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()


def _timed(fn: Any, device: torch.device) -> float:
    if device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    fn()
    if device.type == "cuda":
        torch.cuda.synchronize()
    return time.perf_counter() - t0


def bench_practice(
    env_ids: list[str], device: torch.device, precision: str, steps: int = 5, rounds: int = 3
) -> list[dict]:
    """Practice updates per second (Adam, the literal head of docs/methods.md) per environment,
    three ways on the same network and memory: ``plain`` (the full head and PyTorch's
    default Adam, what one would write first), ``full`` (the full head, fused Adam) and
    ``taken`` (the engine's path: the taken-action slice and fused Adam). Rounds
    alternate the three; each rate is the median over rounds. The max difference of
    loss and gradients between the slice and the full head is on one batch."""
    import tempfile
    from pathlib import Path

    from practicecli.run.engine import Engine
    from practicecli.specs.methods import Collect
    from practicecli.specs.profiles import resolve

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
            learner = eng.learner
            net, mem, popt = learner.practice_net, learner.practice_memory, learner.practice_opt
            assert net is not None and mem is not None and popt is not None
            eng._collect(Collect(200))
            head = net.practice_head
            row["batch_size"] = eng.spec.practice.batch_size
            row["head_parameters"] = head.weight.numel() + head.bias.numel()
            row["head_outputs_per_action"] = int(np.prod(head.state_shape))
            batch = mem.sample(eng.spec.practice.batch_size, np.random.default_rng(0))
            losses, grads = {}, {}
            for mode, spec in specs.items():  # same weights, same batch
                eng.spec = learner.spec = spec
                net.zero_grad(set_to_none=True)
                loss = learner.practice_loss(batch)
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
            lr = eng.spec.practice.lr
            modes = {
                "plain": (specs["full"], torch.optim.Adam(net.parameters(), lr=lr)),
                "full": (specs["full"], popt),
                "taken": (specs["taken"], popt),
            }
            rates: dict[str, list[float]] = {m: [] for m in modes}
            rng = np.random.default_rng(0)
            for spec, opt in modes.values():  # warm-up (Adam's state, allocations)
                eng.spec = eng.learner.spec = spec
                _practice_steps(eng, opt, 1, rng)
            for _ in range(rounds):
                for mode, (spec, opt) in modes.items():
                    eng.spec = eng.learner.spec = spec
                    t = _timed(lambda e=eng, o=opt, r=rng: _practice_steps(e, o, steps, r), device)
                    rates[mode].append(steps / t)
            for mode in modes:
                row[f"{mode}_updates_per_s"] = round(float(np.median(rates[mode])), 2)
            row["taken_vs_plain"] = round(
                row["taken_updates_per_s"] / row["plain_updates_per_s"], 2
            )
            row["taken_vs_full"] = round(row["taken_updates_per_s"] / row["full_updates_per_s"], 2)
            row["rounds"] = rounds
            row["updates_per_round"] = steps
            row["peak_rss_bytes"] = _peak_rss_bytes()
            if device.type == "cuda":
                row["peak_cuda_bytes"] = torch.cuda.max_memory_allocated()
        row["machine"] = machine()
        out.append(row)
    return out


class _StepClock:
    """A reporter that notes the time of RL training's first DQN update (at the end of
    that env step) and of the env step before it."""

    def __init__(self) -> None:
        self.engine: Any = None
        self.rl = False
        self.t_prev: float | None = None
        self.t_before: float | None = None
        self.t_mark: float | None = None
        self.step_at_mark = 0

    def phase_started(
        self, index: int, count: int, name: str, total: int, unit: str, done: int = 0
    ) -> None:
        self.rl = name.startswith("train")

    def advance(self, amount: int = 1) -> None:
        if not self.rl or self.t_mark is not None:
            return
        now = time.perf_counter()
        if self.engine.counters.rl_updates > 0:
            self.t_before, self.t_mark = self.t_prev, now
            self.step_at_mark = self.engine.counters.env_step
        self.t_prev = now

    def episode_done(self, row: dict[str, Any]) -> None:
        pass

    def note(self, message: str) -> None:
        pass


def bench_throughput(
    env_id: str,
    steps: int,
    device: torch.device,
    precision: str,
    compile_: str = "auto",
    replay: int = 100_000,
    learning_starts: int | None = None,
) -> dict:
    """Env steps per second of real base-DQN training at the paper settings (Atari:
    Table 5.2 with a smaller replay; maze: Table 5.1), ``steps`` RL env steps, measured
    after learning starts (the replay holds ``learning_starts`` transitions; the clock
    starts after the first update, which under compile includes compiling: reported
    as ``first_update_s``). ``compile_`` auto compiles as a paper run of the env would,
    not as a short run of ``steps`` would."""
    import tempfile
    from pathlib import Path

    from practicecli.agent.update import compile_wanted
    from practicecli.run.engine import Engine
    from practicecli.specs.profiles import resolve

    atari = not registry.is_grid(env_id)
    if compile_ == "auto":
        compile_ = "on" if compile_wanted(resolve(env_id, "base", "paper")) else "off"
    overrides = {
        "precision": precision,
        "compile": compile_,
        "schedule.rl_budget": str(steps),
        "schedule.budget_unit": "env_steps",
    }
    if atari:
        overrides["dqn.replay_capacity"] = str(replay)
    if learning_starts is not None:
        overrides["dqn.learning_starts"] = str(learning_starts)
    spec = resolve(env_id, "base", "paper", overrides)
    clock = _StepClock()
    with tempfile.TemporaryDirectory() as tmp:
        eng = Engine(spec, 0, Path(tmp) / "run", device, clock)
        clock.engine = eng
        t0 = time.perf_counter()
        eng.run()
        result = eng.counters
        if device.type == "cuda":
            torch.cuda.synchronize()
        t1 = time.perf_counter()
    assert clock.t_mark is not None and clock.t_before is not None
    after = result.env_step - clock.step_at_mark
    return {
        "bench": "throughput",
        "env": env_id,
        "device": str(device),
        "precision": precision,
        "compiled": compile_ == "on",
        "env_steps": result.env_step,
        "episodes": result.episode,
        "learning_starts": spec.dqn.learning_starts,
        "first_update_at_step": clock.step_at_mark,
        "train_every": spec.dqn.train_every,
        "batch_size": spec.dqn.batch_size,
        "replay_capacity": spec.dqn.replay_capacity,
        "sps_after_learning_starts": round(after / (t1 - clock.t_mark), 1),
        # from just before the first update (its compile included), as SB3's clock runs
        "sps_from_first_update": round((after + 1) / (t1 - clock.t_before), 1),
        "sps_overall": round(result.env_step / (t1 - t0), 1),
        "first_update_s": round(clock.t_mark - clock.t_before, 4),
        "wall_s": round(t1 - t0, 1),
        "machine": machine(),
    }
