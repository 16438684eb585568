"""`practice bench update`: DQN updates per second, the engine's update beside a bare
NCHW loop that does the same arithmetic (the floor the engine's plumbing is held to)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from practicecli.agent.replay import Batch
from practicecli.bench.speed import _timed, machine


def _bare_q_network(c: int, h: int, w: int, n_actions: int) -> torch.nn.Module:
    """The Nature-DQN network written out as a plain ``nn.Sequential``."""
    from torch import nn

    from practicecli.agent.networks import conv_output_hw

    oh, ow = conv_output_hw(h, w)
    return nn.Sequential(
        nn.Conv2d(c, 32, 8, 4),
        nn.ReLU(),
        nn.Conv2d(32, 64, 4, 2),
        nn.ReLU(),
        nn.Conv2d(64, 64, 3, 1),
        nn.ReLU(),
        nn.Flatten(),
        nn.Linear(64 * oh * ow, 512),
        nn.ReLU(),
        nn.Linear(512, n_actions),
    )


def random_batches(
    rng: np.random.Generator, batch_size: int, shape: tuple[int, ...], n_actions: int, n: int = 4
) -> list[Batch]:
    """``n`` pre-sampled minibatches of uniform uint8 frames, rewards in {-1, 0, 1} and 1%
    terminal transitions: what the update benchmarks feed every variant alike (replay
    sampling stays out of their figures)."""
    return [
        Batch(
            obs=rng.integers(0, 256, (batch_size, *shape), dtype=np.uint8),
            actions=rng.integers(0, n_actions, batch_size).astype(np.int64),
            rewards=rng.choice(np.array([-1.0, 0.0, 1.0], dtype=np.float32), batch_size),
            next_obs=rng.integers(0, 256, (batch_size, *shape), dtype=np.uint8),
            terminated=rng.random(batch_size) < 0.01,
        )
        for _ in range(n)
    ]


class _BareUpdate:
    """The DQN update as one would write it with no engine around it (CleanRL style):
    NumPy batch -> tensors, target forward under no_grad, Huber, RMSprop step."""

    def __init__(
        self,
        spec: Any,
        obs_shape: tuple[int, ...],
        channels_first: bool,
        n_actions: int,
        device: torch.device,
        channels_last: bool,
    ) -> None:
        d = spec.dqn
        c, h, w = obs_shape if channels_first else (obs_shape[2], obs_shape[0], obs_shape[1])
        self.channels_first, self.device, self.d = channels_first, device, d
        self.bf16 = spec.precision == "bf16"
        self.online = _bare_q_network(c, h, w, n_actions).to(device)
        if d.target_update_env_steps == 1:
            self.target = self.online  # Table 5.1: synced every step
        else:
            self.target = _bare_q_network(c, h, w, n_actions).to(device)
            self.target.load_state_dict(self.online.state_dict())
        if channels_last:
            self.online.to(memory_format=torch.channels_last)
            self.target.to(memory_format=torch.channels_last)
        self.opt = torch.optim.RMSprop(
            self.online.parameters(), lr=d.lr, alpha=d.rmsprop_alpha, eps=d.rmsprop_eps
        )

    def _x(self, a: np.ndarray) -> torch.Tensor:
        t = torch.from_numpy(a).to(self.device)
        t = t if self.channels_first else t.permute(0, 3, 1, 2)
        return t.float() / 255.0

    def __call__(self, b: Any) -> None:
        import contextlib

        from torch.nn import functional as F

        amp = (
            torch.autocast(self.device.type, dtype=torch.bfloat16)
            if self.bf16
            else contextlib.nullcontext()
        )
        obs, next_obs = self._x(b.obs), self._x(b.next_obs)
        actions = torch.from_numpy(b.actions).to(self.device)
        rewards = torch.from_numpy(b.rewards).to(self.device)
        done = torch.from_numpy(b.terminated).to(self.device).float()
        with torch.no_grad(), amp:
            next_q = self.target(next_obs).float().max(dim=1).values
        y = rewards + self.d.gamma * (1.0 - done) * next_q
        with amp:
            q = self.online(obs).float().gather(1, actions[:, None]).squeeze(1)
        loss = F.huber_loss(q, y, delta=self.d.huber_delta)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()


def bench_update(
    env_id: str,
    device: torch.device,
    precision: str,
    compile_: str = "auto",
    updates: int = 30,
    rounds: int = 3,
) -> dict:
    """DQN updates per second: the engine's ``dqn_update`` (paper settings: Table 5.2 for
    Atari, minibatch 64 and a separate target network; Table 5.1 for the maze) beside
    the same update as a bare PyTorch loop, in channels-last (as the engine) and in
    plain NCHW. ``compile_``: as a paper-profile run of the env would (auto), on or
    off; when the engine compiles, its eager update is timed too. Every variant
    consumes the same pre-sampled uint8 minibatches, so replay sampling is not in the
    figure; rounds alternate the variants, medians. The warm-up (3 updates, compiling
    included) is not timed."""
    import tempfile
    from dataclasses import replace

    from practicecli.agent.update import compile_wanted
    from practicecli.run.engine import Engine
    from practicecli.specs.profiles import resolve

    overrides = {"precision": precision, "dqn.replay_capacity": "10000", "compile": compile_}
    spec = resolve(env_id, "base", "paper", overrides)
    compiled = compile_wanted(spec)
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        eng = Engine(spec, 0, Path(tmp) / "run", device)
        shape, n_actions, bs = eng.learner.obs_shape, eng.learner.num_actions, spec.dqn.batch_size
        batches = random_batches(rng, bs, shape, n_actions)
        variants: dict[str, Any] = {"engine": eng.dqn_update}
        if compiled:
            eager_spec = replace(spec, compile="off")
            variants["engine_eager"] = Engine(eager_spec, 0, Path(tmp) / "eager", device).dqn_update
        first = eng.learner.channels_first
        variants["bare"] = _BareUpdate(spec, shape, first, n_actions, device, True)
        variants["bare_nchw"] = _BareUpdate(spec, shape, first, n_actions, device, False)

        def loop(fn: Any, n: int) -> None:
            for i in range(n):
                fn(batches[i % len(batches)])

        for fn in variants.values():  # warm-up: RMSprop state, oneDNN kernels
            loop(fn, 3)
        rates: dict[str, list[float]] = {k: [] for k in variants}
        for _ in range(rounds):
            for name, fn in variants.items():
                rates[name].append(updates / _timed(lambda f=fn: loop(f, updates), device))
    row: dict[str, Any] = {
        "bench": "update",
        "env": env_id,
        "device": str(device),
        "precision": precision,
        "batch_size": bs,
        "separate_target_network": spec.dqn.target_update_env_steps != 1,
        "engine_compiled": compiled,
    }
    for name in variants:
        row[f"{name}_updates_per_s"] = round(float(np.median(rates[name])), 2)
    row["engine_vs_bare"] = round(row["engine_updates_per_s"] / row["bare_updates_per_s"], 3)
    if compiled:
        row["compiled_vs_eager"] = round(
            row["engine_updates_per_s"] / row["engine_eager_updates_per_s"], 3
        )
    row["channels_last_vs_nchw"] = round(
        row["bare_updates_per_s"] / row["bare_nchw_updates_per_s"], 3
    )
    row["rounds"] = rounds
    row["updates_per_round"] = updates
    row["machine"] = machine()
    return row
