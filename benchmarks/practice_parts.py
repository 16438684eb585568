"""Where a practice update's time goes, against what the arithmetic allows (issues 37, 38).

    python benchmarks/practice_parts.py --env maze16 --env breakout --threads 1 --threads 2

For each environment and torch thread count: one practice update of the engine's path
(the paper's batch, the literal head's taken-action slice, fused Adam) split into its
parts (sampling the minibatch, the forward and loss, the backward, the Adam step), each
the median over ``--steps`` updates; then the literal head's own matrix products at the
batch's action groups (forward W[a] h^T, the input gradient g W[a], the weight gradient
g^T h), timed alone. Two limits measured in the same process: a large square fp32
matrix product (what this CPU's GEMM reaches at this thread count) and a copy of a
tensor the size of the head (what memory reaches). Each product's GFLOP/s is set beside
the first, Adam's bytes per second (it reads parameter, gradient and both moments and
writes three of them back: 7 x 4 bytes per parameter) beside the second. Measure with
nothing else running (pause the lanes with SIGINT). One JSON line per (env, threads)
goes to ``--out`` (benchmarks/out/practice_parts.jsonl, rewritten); each records its
machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from practicecli.bench.speed import machine
from practicecli.run.engine import Engine
from practicecli.specs.methods import Collect
from practicecli.specs.profiles import resolve

OUT = Path(__file__).resolve().parent / "out" / "practice_parts.jsonl"


def _median_ms(fn: Any, reps: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000 * statistics.median(times)


def limits(head_params: int, reps: int = 5) -> dict[str, float]:
    """This process's GEMM GFLOP/s (a 2048 x 2048 x 2048 fp32 product) and copy GB/s (a
    head-sized fp32 tensor read and written once)."""
    a, b = torch.randn(2048, 2048), torch.randn(2048, 2048)
    ms = _median_ms(lambda: a @ b, reps)
    src = torch.randn(head_params)
    dst = torch.empty_like(src)
    copy_ms = _median_ms(lambda: dst.copy_(src), reps)
    return {
        "gemm_gflops": round(2 * 2048**3 / ms / 1e6, 1),
        "copy_gb_per_s": round(2 * 4 * head_params / copy_ms / 1e6, 1),
    }


def torso_flops(net: torch.nn.Module, shape: tuple[int, ...]) -> int:
    """Multiply-adds x 2 of one sample's forward through the torso (3 convs, the dense)."""
    total, x = 0, torch.zeros(1, *shape)
    torso = net.torso
    for conv in (torso.conv1, torso.conv2, torso.conv3):
        x = conv(x)
        k = conv.in_channels * conv.kernel_size[0] * conv.kernel_size[1]
        total += 2 * x.numel() * k
    return total + 2 * torso.fc.in_features * torso.fc.out_features


def parts(env_id: str, steps: int) -> dict[str, Any]:
    paper = resolve(env_id, "one-step", "paper")
    spec = resolve(
        env_id, "one-step", "smoke", {"practice.batch_size": str(paper.practice.batch_size)}
    )
    with tempfile.TemporaryDirectory() as tmp:
        eng = Engine(spec, 0, Path(tmp) / "run", torch.device("cpu"))
        learner = eng.learner
        mem, opt, net = learner.practice_memory, learner.practice_opt, learner.practice_net
        assert mem is not None and opt is not None and net is not None
        eng._collect(Collect(max(200, 2 * spec.practice.batch_size)))
        rng = np.random.default_rng(0)
        bs = spec.practice.batch_size
        t: dict[str, list[float]] = {"sample": [], "forward": [], "backward": [], "adam": []}
        for i in range(steps + 2):  # two warm-up updates (Adam's state, allocations)
            c0 = time.perf_counter()
            batch = mem.sample(bs, rng)
            c1 = time.perf_counter()
            loss = learner.practice_loss(batch)
            c2 = time.perf_counter()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            c3 = time.perf_counter()
            opt.step()
            c4 = time.perf_counter()
            if i >= 2:
                for k, (x, y) in zip(t, ((c0, c1), (c1, c2), (c2, c3), (c3, c4)), strict=True):
                    t[k].append(1000 * (y - x))
        head = net.practice_head
        head_params = head.weight.numel() + head.bias.numel()
        params = sum(p.numel() for p in net.parameters())
        ms = {k: round(statistics.median(v), 1) for k, v in t.items()}
        # the head's products at this batch's action groups, alone
        actions = torch.from_numpy(batch.actions)
        h = torch.rand(bs, 512)
        d = head.weight.shape[1]
        prods = {"forward W[a] h^T": 0.0, "input grad g W[a]": 0.0, "weight grad g^T h": 0.0}
        # the forward written the other way (h W[a]^T): faster here, but is it bitwise
        # the engine's? (if not, taking it would change rows)
        other_ms, other_diff = 0.0, 0.0
        flops = 0
        for a in torch.unique(actions).tolist():
            idx = (actions == a).nonzero(as_tuple=True)[0]
            w, b, hi = head.weight[a].detach(), head.bias[a].detach(), h[idx]
            g = torch.rand(len(idx), d)
            out = torch.empty(d, 512)
            prods["forward W[a] h^T"] += _median_ms(
                lambda w=w, b=b, hi=hi: torch.addmm(b[:, None], w, hi.t()), 3
            )
            prods["input grad g W[a]"] += _median_ms(lambda g=g, w=w: g @ w, 3)
            prods["weight grad g^T h"] += _median_ms(  # as the engine: a zeroed block + addmm_
                lambda g=g, hi=hi, out=out: out.zero_().addmm_(g.t(), hi), 3
            )
            other_ms += _median_ms(lambda w=w, b=b, hi=hi: torch.addmm(b, hi, w.t()), 3)
            mine = torch.addmm(b[:, None], w, hi.t()).t()
            other = torch.addmm(b, hi, w.t())
            other_diff = max(other_diff, float((mine - other).abs().max()))
            flops += 2 * len(idx) * 512 * d
        lim = limits(head_params)
        shape = tuple(learner.tensors.nchw_u8(batch.obs).shape[1:])
        with torch.no_grad():
            per_sample = torso_flops(net, shape)
        adam_gb_s = 7 * 4 * params / (ms["adam"] / 1000) / 1e9
        return {
            "bench": "practice_parts",
            "env": env_id,
            "torch_threads": torch.get_num_threads(),
            "batch_size": bs,
            "actions": int(head.weight.shape[0]),
            "head_outputs_per_action": d,
            "head_parameters": head_params,
            "parameters": params,
            # a DQN update: forward and backward (3x) of the online torso and the target's
            # forward on the batch, so 4 x this x the RL batch
            "torso_forward_gflop_per_sample": round(per_sample / 1e9, 4),
            "ms": ms,
            "ms_total": round(sum(ms.values()), 1),
            "updates_per_s": round(1000 / sum(ms.values()), 3),
            "head_products_ms": {k: round(v, 1) for k, v in prods.items()},
            "head_products_gflops": {k: round(flops / v / 1e6, 1) for k, v in prods.items()},
            "forward_other_way_ms": round(other_ms, 1),
            "forward_other_way_max_diff": other_diff,
            "adam_gb_per_s": round(adam_gb_s, 1),
            **lim,
            "steps": steps,
            "machine": machine(),
        }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--env", action="append", default=None)
    ap.add_argument("--threads", type=int, action="append", default=None)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    torch.set_flush_denormal(True)  # as the engine runs
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w") as f:
        for threads in args.threads or [1]:
            torch.set_num_threads(threads)
            for env_id in args.env or ["maze16"]:
                row = parts(env_id, args.steps)
                print(json.dumps(row), flush=True)
                f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
