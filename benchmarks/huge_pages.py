"""Transparent huge pages for PyTorch's CPU tensors (``THP_MEM_ALLOC_ENABLE``, which
``practicecli/__init__.py`` sets to 1 unless the user has set it): their cost or gain.

    python benchmarks/huge_pages.py --rounds 3 --updates 30

Each round runs two fresh processes, one with the setting off and one with it on (the
order alternates from round to round), each timing, on one torch thread, the engine's
compiled maze16 DQN update (paper settings, the same pre-sampled minibatches) and the
engine's maze16 practice update (taken-action slice of the literal head, fused Adam),
then hashing every weight: the two settings must give the same bits. Prints one JSON
object (medians over rounds of each process's median ms per update) and writes it to
``--out`` (benchmarks/out/huge_pages.json). Measure with nothing else running (pause the
lanes with SIGINT).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def _anon_huge_kb() -> int | None:
    """This process's memory on transparent huge pages, in kB (None off Linux)."""
    try:
        text = Path("/proc/self/smaps_rollup").read_text()
    except OSError:
        return None
    line = next((ln for ln in text.splitlines() if ln.startswith("AnonHugePages:")), None)
    return int(line.split()[1]) if line else None


def child(updates: int) -> dict[str, Any]:
    import numpy as np
    import torch

    from practicecli.agent import losses
    from practicecli.agent.networks import PracticeNetwork
    from practicecli.bench.update import random_batches
    from practicecli.run.engine import Engine
    from practicecli.specs.profiles import resolve

    torch.set_num_threads(1)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    digest = hashlib.sha256()
    spec = resolve("maze16", "base", "paper", {"compile": "on"})
    with tempfile.TemporaryDirectory() as tmp:
        eng = Engine(spec, 0, Path(tmp) / "run", torch.device("cpu"))
        shape, n_actions, bs = eng.learner.obs_shape, eng.learner.num_actions, spec.dqn.batch_size
        batches = random_batches(rng, bs, shape, n_actions)
        dqn = []
        for i in range(updates + 3):  # 3 warm-up updates: the compile, RMSprop's state
            t0 = time.perf_counter()
            eng.dqn_update(batches[i % 4])
            dqn.append(time.perf_counter() - t0)
        for p in eng.learner.q_net.parameters():
            digest.update(p.detach().numpy().tobytes())
    net = PracticeNetwork(3, 160, 160, 4, (3, 160, 160))
    opt = torch.optim.Adam(net.parameters(), lr=spec.practice.lr, fused=True)
    practice = []
    for _ in range(max(4, updates // 3) + 2):  # 2 warm-up updates: Adam's state
        x = torch.from_numpy(rng.integers(0, 256, (bs, 3, 160, 160), dtype=np.uint8)) / 255.0
        a = torch.from_numpy(rng.integers(0, 4, bs))
        target = torch.rand(bs, 3, 160, 160) * 2 - 1
        t0 = time.perf_counter()
        loss = losses.practice_loss(net.predict_taken(x, a), target)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        practice.append(time.perf_counter() - t0)
    for p in net.parameters():
        digest.update(p.detach().numpy().tobytes())
    return {
        "thp": os.environ.get("THP_MEM_ALLOC_ENABLE"),
        "dqn_ms": round(1000 * statistics.median(dqn[3:]), 1),
        "practice_ms": round(1000 * statistics.median(practice[2:]), 1),
        "anon_huge_kb": _anon_huge_kb(),
        "digest": digest.hexdigest(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--updates", type=int, default=30, help="timed DQN updates per process")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "out" / "huge_pages.json")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.updates)))
        return
    from practicecli.bench.speed import machine

    runs: dict[str, list[dict[str, Any]]] = {"0": [], "1": []}
    for r in range(args.rounds):
        for value in ("0", "1") if r % 2 == 0 else ("1", "0"):
            env = {**os.environ, "THP_MEM_ALLOC_ENABLE": value, "PYTHONPATH": str(ROOT)}
            cmd = [sys.executable, __file__, "--child", "--updates", str(args.updates)]
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            runs[value].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    side = {
        name: {
            kind: round(statistics.median(r[kind] for r in runs[value]), 1)
            for kind in ("dqn_ms", "practice_ms")
        }
        | {"anon_huge_kb": max((r["anon_huge_kb"] or 0) for r in runs[value])}
        for name, value in (("off", "0"), ("on", "1"))
    }
    row = {
        "bench": "huge_pages",
        "env": "maze16",
        "torch_threads": 1,
        "rounds": args.rounds,
        "dqn_updates_per_process": args.updates,
        "off": side["off"],
        "on": side["on"],
        "dqn_on_vs_off": round(side["on"]["dqn_ms"] / side["off"]["dqn_ms"], 3),
        "practice_on_vs_off": round(side["on"]["practice_ms"] / side["off"]["practice_ms"], 3),
        "same_bits": len({r["digest"] for rs in runs.values() for r in rs}) == 1,
        "per_process": runs,
        "machine": {**machine(), "threads": 1},  # the timed processes' torch threads
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(row, indent=2) + "\n")
    print(json.dumps({k: v for k, v in row.items() if k != "per_process"}, indent=2))


if __name__ == "__main__":
    main()
