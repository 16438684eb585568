"""Breakout training throughput beside Stable-Baselines3's DQN, in one script run.

    pip install -e ".[bench]"
    python benchmarks/vs_sb3.py --steps 20000 --rounds 2

Each round runs, one after the other and each in a fresh process (so that one's replay
and allocator do not weigh on the next): ours at fp32 (``practice bench throughput``,
whose ``--compile auto`` compiles the update as a paper Breakout run does), ours at
fp32 with ``--compile off`` (the eager engine, unless ``--no-eager``), SB3's DQN, and
ours with ``--precision bf16`` (compiled). Both clocks start at the same event, just
before the first learning update (SB3: at env step 10,000, its first update comes with
the next rollout; ours: at the end of the env step before the first update), so ours
includes the one-off compile of the update, which is also reported on its own
(``ours_first_update_s``) with the rate after it. The figure is env steps per second
from the first update on, on the same settings (Table 5.2): replay 100,000, learning
starts at 10,000 steps, one update of a minibatch of 64 every 4 steps, target network
synced every 10,000 steps, RMSprop (lr 1e-4, alpha 0.99, eps 1e-8), Huber loss,
gamma 0.99, epsilon linear from 1 to 0.1 over 1,000,000 steps, the Nature-DQN network,
on the CPU with torch's default threads. SB3 runs on its own Atari wrappers
(``make_atari_env``: no-op starts, frame skip 4 with max-pooling, life loss terminal,
fire reset, 84x84 grey, clipped rewards) with a 4-frame stack: what an SB3 user would
run. Medians over rounds, ratios of medians; JSON to ``benchmarks/out/`` and stdout.
SB3 is a benchmark-only dependency (the ``bench`` extra), never a runtime one.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def sb3_worker(steps: int) -> dict:
    """One SB3 DQN training run; env steps per second after learning starts."""
    import ale_py
    import gymnasium as gym
    import torch
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_atari_env
    from stable_baselines3.common.vec_env import VecFrameStack

    gym.register_envs(ale_py)
    learning_starts = 10_000

    class Clock(BaseCallback):
        t_mark: float | None = None

        def _on_step(self) -> bool:
            if self.num_timesteps == learning_starts:
                self.t_mark = time.perf_counter()
            return True

    env = VecFrameStack(make_atari_env("BreakoutNoFrameskip-v4", n_envs=1, seed=0), n_stack=4)
    model = DQN(
        "CnnPolicy",
        env,
        learning_rate=1e-4,
        buffer_size=100_000,
        learning_starts=learning_starts,
        batch_size=64,
        gamma=0.99,
        train_freq=4,
        gradient_steps=1,
        target_update_interval=10_000,
        exploration_initial_eps=1.0,
        exploration_final_eps=0.1,
        exploration_fraction=1_000_000 / steps,  # linear over 1M steps, as ours
        max_grad_norm=float("inf"),  # ours does not clip
        policy_kwargs={
            "optimizer_class": torch.optim.RMSprop,
            "optimizer_kwargs": {"alpha": 0.99, "eps": 1e-8},
        },
        device="cpu",
        seed=0,
        verbose=0,
    )
    clock = Clock()
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, callback=clock)
    t1 = time.perf_counter()
    assert clock.t_mark is not None
    import stable_baselines3

    return {
        "bench": "throughput",
        "impl": "sb3",
        "sb3": stable_baselines3.__version__,
        "env_steps": steps,
        "learning_starts": learning_starts,
        "sps_after_learning_starts": round((steps - learning_starts) / (t1 - clock.t_mark), 1),
        "sps_overall": round(steps / (t1 - t0), 1),
        "wall_s": round(t1 - t0, 1),
        "threads": torch.get_num_threads(),
    }


def _run_json(cmd: list[str]) -> dict:
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--no-bf16", action="store_true", help="skip ours at bf16")
    ap.add_argument("--no-eager", action="store_true", help="skip ours with --compile off")
    ap.add_argument("--sb3-worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, default=HERE / "out" / "vs_sb3_breakout.json")
    args = ap.parse_args()
    if args.sb3_worker:
        print(json.dumps(sb3_worker(args.steps)))
        return

    ours = [sys.executable, "-m", "practicecli", "bench", "throughput", "--env", "breakout"]
    ours += ["--steps", str(args.steps), "--device", "cpu", "--json"]
    variants = {"ours_fp32": ours}
    if not args.no_eager:
        variants["ours_fp32_eager"] = [*ours, "--compile", "off"]
    variants["sb3"] = [sys.executable, __file__, "--sb3-worker", "--steps", str(args.steps)]
    if not args.no_bf16:
        variants["ours_bf16"] = [*ours, "--precision", "bf16"]
    runs: dict[str, list[dict]] = {k: [] for k in variants}
    for r in range(args.rounds):
        for name, cmd in variants.items():
            row = _run_json(cmd)
            runs[name].append(row)
            print(f"round {r + 1} {name}: {row['sps_after_learning_starts']} sps", flush=True)

    def clock(name: str, row: dict) -> float:  # the symmetric clock of each side
        return row["sps_after_learning_starts" if name == "sb3" else "sps_from_first_update"]

    med = {k: statistics.median(clock(k, row) for row in v) for k, v in runs.items()}
    after = {
        k: statistics.median(row["sps_after_learning_starts"] for row in v)
        for k, v in runs.items()
        if k != "sb3"
    }
    compile_s = {
        k: statistics.median(row["first_update_s"] for row in v)
        for k, v in runs.items()
        if k != "sb3"
    }
    from practicecli.bench.speed import machine

    result = {
        "bench": "vs_sb3",
        "env": "breakout",
        "steps": args.steps,
        "rounds": args.rounds,
        "clock": "from just before the first learning update, on both sides",
        "median_sps_from_first_update": med,
        "ratio_fp32_vs_sb3": round(med["ours_fp32"] / med["sb3"], 2),
        "ours_first_update_s": compile_s,
        "ours_median_sps_after_first_update": after,
        "machine": {**machine(), "python": sys.version.split()[0]},
        "runs": runs,
    }
    if "ours_bf16" in med:
        result["ratio_bf16_vs_sb3"] = round(med["ours_bf16"] / med["sb3"], 2)
    if "ours_fp32_eager" in med:
        result["ratio_fp32_eager_vs_sb3"] = round(med["ours_fp32_eager"] / med["sb3"], 2)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(f".{args.out.name}.tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    tmp.replace(args.out)
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}))


if __name__ == "__main__":
    main()
