"""The DQN gradient step, and the tensor plumbing it shares with acting and practice.

``Tensors`` turns the replay's uint8 numpy batches into the networks' input on the run's
device (a view for the maze's HWC images, pinned copies for CUDA) and owns bf16 autocast.
``DQNUpdate`` is one Huber TD loss and one RMSprop step on a minibatch, compiled with
``torch.compile`` or eager, decided once per run (``compile_wanted``) and kept through
every resume: compiled and eager arithmetic differ in the last bits.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from practicecli.agent import losses
from practicecli.agent.replay import Batch
from practicecli.errors import RunFailure
from practicecli.specs.config import DQNConfig, RunSpec
from practicecli.specs.methods import Train, build_schedule

# compile=auto compiles the DQN update of runs with at least this many RL env steps
# (Atari quick and paper): about 30 s of compiling here, repaid in about 40,000 steps.
COMPILE_AUTO_MIN_STEPS = 100_000


def compile_wanted(spec: RunSpec) -> bool:
    """``compile``: on, off, or auto (on for at least COMPILE_AUTO_MIN_STEPS RL steps)."""
    if spec.compile != "auto":
        return spec.compile == "on"
    schedule = build_schedule(spec)
    steps = sum(p.amount for p in schedule if isinstance(p, Train) and p.unit == "env_steps")
    return steps >= COMPILE_AUTO_MIN_STEPS


def arithmetic(threads: int, compiled: bool) -> dict[str, Any]:
    """What a run computes with, fixed when it starts and kept through every resume:
    rows depend on the torch thread count (the CPU kernels' summation order) and on
    compiled against eager arithmetic."""
    return {"torch_threads": threads, "compile": compiled}


def arithmetic_notes(started: dict[str, Any], spec: RunSpec, run: str) -> list[str]:
    """What a resume keeps that this process would have chosen differently."""
    notes = []
    threads, now = int(started["torch_threads"]), torch.get_num_threads()
    if threads != now:
        notes.append(
            f"{run}: resumes with the {threads} torch thread(s) it started with, not {now} "
            "(rows depend on the thread count)"
        )
    compiled = bool(started["compile"])
    if compiled != compile_wanted(spec):
        notes.append(
            f"{run}: resumes with the DQN update {'compiled' if compiled else 'eager'} as it "
            f"started (compile={spec.compile})"
        )
    return notes


class Tensors:
    """numpy uint8 observations -> device tensors; bf16 autocast under --precision bf16."""

    def __init__(self, device: torch.device, channels_first: bool, precision: str) -> None:
        self.device, self.channels_first, self.precision = device, channels_first, precision

    def autocast(self) -> contextlib.AbstractContextManager[Any]:
        if self.precision == "bf16":
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def to_device(self, a: np.ndarray) -> torch.Tensor:
        t = torch.from_numpy(a)
        if self.device.type == "cuda":
            return t.pin_memory().to(self.device, non_blocking=True)
        return t

    def nchw_u8(self, obs: np.ndarray) -> torch.Tensor:
        """uint8 observations as (B, C, H, W) on the device (a view for the maze)."""
        t = self.to_device(obs)
        return t if self.channels_first else t.permute(0, 3, 1, 2)

    def to_input(self, obs: np.ndarray) -> torch.Tensor:
        """uint8 observations -> the network's float input (see ``pixels``)."""
        return self.pixels(self.nchw_u8(obs))

    def pixels(self, u8: torch.Tensor) -> torch.Tensor:
        """uint8 (B, C, H, W) -> float in [0, 1], bf16 under --precision bf16 (what
        autocast would cast it to anyway: one pass over the batch instead of two)."""
        dtype = torch.bfloat16 if self.precision == "bf16" else torch.float32
        return u8.to(dtype).div_(255.0)


class DQNUpdate:
    """Huber(Q(s, a), r + γ (1 - terminal) max_a' Q_target(s', a')) and an RMSprop step.

    ``compiled``: build both with torch.compile at the first call. Where torch.compile
    cannot build them (no C++ compiler, a platform inductor does not support),
    ``compile_mode`` ``on`` fails the run and ``auto`` goes on eagerly (``note`` says so).
    Compilation fails before the graph runs, so nothing is applied twice.
    """

    def __init__(
        self,
        q_net: torch.nn.Module,
        target_net: torch.nn.Module,
        optimizer: torch.optim.Optimizer,
        dqn: DQNConfig,
        tensors: Tensors,
        compiled: bool,
        compile_mode: str,
        note: Callable[[str], None],
    ) -> None:
        self.q_net, self.target_net, self.optimizer = q_net, target_net, optimizer
        self.dqn, self.tensors = dqn, tensors
        self.wanted, self.compile_mode, self.note = compiled, compile_mode, note
        self.fns: tuple[Any, Any] | None = None  # (loss, step), built at the first call
        self.compiled = False  # whether ``fns`` are torch.compile'd

    def __call__(self, batch: Batch) -> torch.Tensor:
        """One gradient step on a minibatch; returns the (detached) loss."""
        t = self.tensors
        args = (
            t.nchw_u8(batch.obs),
            t.nchw_u8(batch.next_obs),
            t.to_device(batch.actions),
            t.to_device(batch.rewards),
            t.to_device(batch.terminated),
        )
        loss = self._call(0, *args)  # the TD loss
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self._call(1)  # the RMSprop step
        return loss.detach()

    def td_loss(
        self,
        obs_u8: torch.Tensor,
        next_u8: torch.Tensor,
        actions: torch.Tensor,
        rewards: torch.Tensor,
        terminated: torch.Tensor,
    ) -> torch.Tensor:
        """The TD loss on uint8 pixels."""
        t, d = self.tensors, self.dqn
        obs, next_obs = t.pixels(obs_u8), t.pixels(next_u8)
        with torch.no_grad(), t.autocast():
            next_q = self.target_net(next_obs).float()
        y = losses.td_target(rewards, next_q, terminated, d.gamma)
        with t.autocast():
            q = self.q_net(obs).float().gather(1, actions[:, None]).squeeze(1)
        return losses.huber(q, y, d.huber_delta)

    def eager(self) -> tuple[Any, Any]:
        return self.td_loss, self.optimizer.step

    def _build(self) -> tuple[Any, Any]:
        if not self.wanted:
            return self.eager()
        # Compiled once per run (recompiled when a freeze changes requires_grad or a
        # resume replaces the optimizer's state): fuses the pixel scaling into the
        # first convolution's input, the ReLUs and the loss, and RMSprop's updates.
        # Dynamo's caches are keyed on the code, not the run: clear the previous run's
        # graphs, or a process that runs many runs would reach its recompile limit.
        torch.compiler.reset()
        # Dynamo warns once that it skips the optimizer's profiler annotation: noise.
        logging.getLogger("torch._dynamo.variables.ctx_manager").setLevel(logging.ERROR)
        self.compiled = True
        return torch.compile(self.td_loss), torch.compile(self.optimizer.step)

    def _call(self, which: int, *args: Any) -> Any:
        """The loss (0) or the step (1), building both at the first update."""
        if self.fns is None:
            self.fns = self._build()
        if not self.compiled:
            return self.fns[which](*args)
        try:
            return self.fns[which](*args)
        except torch._dynamo.exc.TorchDynamoException as exc:
            # BackendCompilerFailed reads "backend='inductor' raised:", then the cause
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            cause = next((ln for ln in lines if not ln.endswith("raised:")), "")
            reason = f"{type(exc).__name__}: {cause}"
            if self.compile_mode == "on":
                raise RunFailure(f"compile=on: torch.compile failed ({reason})") from None
            self.note(f"torch.compile failed ({reason}); the DQN update runs eagerly")
            self.fns, self.compiled = self.eager(), False
            return self.fns[which](*args)

    def close(self) -> None:
        """Drop the compiled graphs (they hold the networks)."""
        if self.compiled:
            torch.compiler.reset()
        self.fns = None
