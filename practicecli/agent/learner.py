"""The agent of one run: its networks, optimizers, memories and RNGs, and every step
that changes them (acting, the DQN update, the practice update, transfer, freezing,
the target sync), with their state for checkpoints.

The engine (``engine.py``) owns one ``Learner`` and decides *when* each step happens:
the phase schedule, the environment, the counters and the files. Nothing here knows of
phases, episodes or run directories.
"""

from __future__ import annotations

import io
import random
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from practicecli.agent import losses
from practicecli.agent.networks import PracticeNetwork, QNetwork, set_frozen, transfer_layers
from practicecli.agent.plain import as_tensors
from practicecli.agent.replay import Batch, ReplayMemory
from practicecli.agent.update import DQNUpdate, Tensors
from practicecli.specs.config import RunSpec


class Learner:
    """Q network (and target), practice network, RMSprop and Adam, replay and practice
    memories, the RNGs of acting and of both minibatch streams."""

    def __init__(
        self,
        spec: RunSpec,
        seed: int,
        obs_shape: tuple[int, ...],
        channels_first: bool,
        num_actions: int,
        device: torch.device,
        practice_network: bool,
        practice_memory: bool,
    ) -> None:
        """Call after ``torch.manual_seed(seed)``: the networks draw their initial
        weights from torch's global RNG, Q network first, then the practice network."""
        self.spec, self.device = spec, device
        act, rep, prc = np.random.SeedSequence(seed).spawn(3)
        self.act_rng = np.random.default_rng(act)  # ε-greedy and random actions
        self.replay_rng = np.random.default_rng(rep)  # RL minibatches
        self.practice_rng = np.random.default_rng(prc)  # practice minibatches
        self.obs_shape, self.channels_first = obs_shape, channels_first
        if channels_first:
            c, h, w = obs_shape
        else:
            h, w, c = obs_shape
        # Δs over the whole observation, or (Atari) only its newest frame
        self.target_channels = 1 if spec.practice.target == "last_frame" else c
        self.num_actions = num_actions
        self.tensors = Tensors(device, channels_first, spec.precision)
        self.q_net = QNetwork(c, h, w, num_actions).to(device)
        self.practice_net: PracticeNetwork | None = None
        if practice_network:
            self.practice_net = PracticeNetwork(
                c, h, w, num_actions, (self.target_channels, h, w)
            ).to(device)
        d = spec.dqn
        if d.target_update_unit == "env_steps" and d.target_update_env_steps == 1:
            # Synced after every step (Table 5.1 read literally): the target equals the
            # online network as it was before the update, so no copy is needed.
            self.target_net = self.q_net
        else:
            self.target_net = QNetwork(c, h, w, num_actions).to(device)
            self.target_net.load_state_dict(self.q_net.state_dict())
            self.target_net.requires_grad_(False)
        for net in (self.q_net, self.target_net, self.practice_net):
            if net is not None:
                net.to(memory_format=torch.channels_last)
        self.rl_opt = torch.optim.RMSprop(
            self.q_net.parameters(),
            lr=d.lr,
            alpha=d.rmsprop_alpha,
            eps=d.rmsprop_eps,
            centered=d.rmsprop_centered,
        )
        self.practice_opt: torch.optim.Adam | None = None
        if self.practice_net is not None:
            self.practice_opt = torch.optim.Adam(
                self.practice_net.parameters(), lr=spec.practice.lr, fused=True
            )
        self.replay = self._memory(d.replay_capacity)
        self.practice_memory: ReplayMemory | None = None
        if practice_memory:
            self.practice_memory = self._memory(spec.practice.memory_size)
        self.frozen: tuple[str, ...] = ()
        self.frozen_networks: tuple[str, ...] = ()
        self.update: DQNUpdate | None = None  # built at the first update

    def _memory(self, capacity: int) -> ReplayMemory:
        return ReplayMemory.for_observations(capacity, self.obs_shape, self.channels_first)

    @property
    def has_target_copy(self) -> bool:
        """Whether the target network is a copy (else it is the online network)."""
        return self.target_net is not self.q_net

    # -- steps ------------------------------------------------------------------------
    def act(self, obs: np.ndarray, eps: float) -> int:
        """ε-greedy: the random draw comes first, so the RNG stream is the same either way."""
        if self.act_rng.random() < eps:
            return int(self.act_rng.integers(self.num_actions))
        return self.greedy(obs)

    def greedy(self, obs: np.ndarray) -> int:
        with torch.inference_mode(), self.tensors.autocast():
            q = self.q_net(self.tensors.to_input(np.asarray(obs)[None]))
        return int(q.argmax(dim=1).item())

    def greedy_episode(
        self, env: Any, seed: int, eps: float = 0.0, max_steps: int = 0
    ) -> tuple[float, int, bool]:
        """One evaluation episode from a reset seeded by ``seed``: greedy, or ε-greedy
        with an RNG of its own seeded by ``seed`` too; nothing stored, trained on or
        drawn from the RNGs of training. Cut after ``max_steps`` agent steps (0: the
        environment's own cap). Its score (the raw game score on Atari), length, and
        whether it ended in a terminal state."""
        from practicecli.envs.registry import game_over

        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        total, length = 0.0, 0
        while True:
            explore = eps > 0.0 and rng.random() < eps
            action = int(rng.integers(self.num_actions)) if explore else self.greedy(obs)
            obs, reward, term, trunc, info = env.step(action)
            total += float(info.get("raw_reward", reward))
            length += 1
            if game_over(term, trunc, info) or length == max_steps:
                return total, length, bool(term)

    def random_action(self) -> int:
        return int(self.act_rng.integers(self.num_actions))

    def dqn_update(
        self, batch: Batch, compiled: bool, note: Callable[[str], None] = print
    ) -> torch.Tensor:
        """One DQN gradient step on a minibatch (``update.DQNUpdate``); the loss. The
        update is built at the first call, compiled or eager as ``compiled`` says."""
        if self.update is None:
            self.update = DQNUpdate(
                self.q_net, self.target_net, self.rl_opt, self.spec.dqn, self.tensors,
                compiled, self.spec.compile, note,
            )  # fmt: skip
        return self.update(batch)

    def rl_batch(self) -> Batch:
        return self.replay.sample(self.spec.dqn.batch_size, self.replay_rng)

    def practice_step(self, memory: ReplayMemory) -> torch.Tensor:
        """One Adam step on the practice loss of a minibatch from ``memory``; the loss."""
        assert self.practice_opt is not None
        batch = memory.sample(self.spec.practice.batch_size, self.practice_rng)
        loss = self.practice_loss(batch)
        self.practice_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.practice_opt.step()
        return loss

    def practice_loss(self, batch: Batch) -> torch.Tensor:
        """The practice loss of one minibatch, through the full or the sliced head."""
        net = self.practice_net
        assert net is not None
        obs_u8 = self.tensors.nchw_u8(batch.obs)
        next_u8 = self.tensors.nchw_u8(batch.next_obs)
        x = obs_u8.float().div_(255.0)
        tc = self.target_channels
        delta = losses.state_difference(obs_u8[:, -tc:], next_u8[:, -tc:])
        actions = self.tensors.to_device(batch.actions)
        with self.tensors.autocast():
            if self.spec.practice.head == "taken":
                pred = net.predict_taken(x, actions)
            else:
                pred = net(x)[torch.arange(len(actions), device=self.device), actions]
        return losses.practice_loss(pred, delta)

    def transfer(self, source: str, dest: str, layers: tuple[str, ...]) -> None:
        nets = {"q": self.q_net, "practice": self.practice_net}
        src, dst = nets[source], nets[dest]
        assert src is not None and dst is not None
        transfer_layers(src, dst, layers)
        if dst is self.q_net and self.has_target_copy:
            self.target_net.load_state_dict(self.q_net.state_dict())

    def freeze(self, layers: tuple[str, ...], networks: tuple[str, ...]) -> None:
        self.frozen = tuple(dict.fromkeys(self.frozen + layers))
        self.frozen_networks = tuple(dict.fromkeys(self.frozen_networks + networks))
        nets = {"q": self.q_net, "practice": self.practice_net}
        for name in networks:
            net = nets[name]
            if net is not None:
                set_frozen(net, layers)

    def sync_target(self) -> None:
        self.target_net.load_state_dict(self.q_net.state_dict())

    # -- checks, snapshots and state ------------------------------------------------
    def non_finite_network(self) -> str | None:
        """The first network whose weights are not all finite ('Q' or 'practice')."""
        for label, net in {"Q": self.q_net, "practice": self.practice_net}.items():
            if net is not None and not all(bool(torch.isfinite(p).all()) for p in net.parameters()):
                return label
        return None

    def snapshot(self, extra: dict[str, Any]) -> bytes:
        """Torso weights of both networks (what the activation figures read)."""
        snap: dict[str, Any] = {"q": self.q_net.torso.state_dict()}
        if self.practice_net is not None:
            snap["practice"] = self.practice_net.torso.state_dict()
        buf = io.BytesIO()
        torch.save(snap | extra, buf)
        return buf.getvalue()

    def state_dict(self, keep_practice_net: bool, keep_practice_memory: bool) -> dict[str, Any]:
        """Everything that learns or draws; the practice network and memory only when
        the rest of the schedule still uses them."""
        state: dict[str, Any] = {
            "q_net": self.q_net.state_dict(),
            "rl_opt": self.rl_opt.state_dict(),
            "frozen": self.frozen,
            "frozen_networks": self.frozen_networks,
            "replay": as_tensors(self.replay.state_dict()),
            "rng": {
                "act": self.act_rng.bit_generator.state,
                "replay": self.replay_rng.bit_generator.state,
                "practice": self.practice_rng.bit_generator.state,
                "torch": torch.get_rng_state(),
                "python": random.getstate(),  # unused by the engine; kept for extensions
            },
        }
        if self.has_target_copy:
            state["target_net"] = self.target_net.state_dict()
        if self.practice_net is not None and keep_practice_net:
            assert self.practice_opt is not None
            state["practice_net"] = self.practice_net.state_dict()
            state["practice_opt"] = self.practice_opt.state_dict()
        if self.practice_memory is not None and keep_practice_memory:
            state["practice_memory"] = as_tensors(self.practice_memory.state_dict())
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["frozen"]:
            self.freeze(tuple(state["frozen"]), tuple(state["frozen_networks"]))
        self.q_net.load_state_dict(state["q_net"])
        self.rl_opt.load_state_dict(state["rl_opt"])
        if "target_net" in state:
            self.target_net.load_state_dict(state["target_net"])
        if "practice_net" in state and self.practice_net is not None:
            assert self.practice_opt is not None
            self.practice_net.load_state_dict(state["practice_net"])
            self.practice_opt.load_state_dict(state["practice_opt"])
        self.replay.load_state_dict(state["replay"])
        if "practice_memory" in state and self.practice_memory is not None:
            self.practice_memory.load_state_dict(state["practice_memory"])
        rng = state["rng"]
        self.act_rng.bit_generator.state = rng["act"]
        self.replay_rng.bit_generator.state = rng["replay"]
        self.practice_rng.bit_generator.state = rng["practice"]
        torch.set_rng_state(rng["torch"])
        if "python" in rng:  # not in checkpoints written before it was kept
            random.setstate(rng["python"])

    def close(self) -> None:
        if self.update is not None:
            self.update.close()
        self.__dict__.clear()
