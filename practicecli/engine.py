"""One engine for every method: it walks a phase schedule (``methods.py``).

A run is a ``RunSpec`` and a seed. The engine owns the networks, the memories, the
optimizers, the RNGs and the counters; each phase kind is one small method here:
``_collect``, ``_practice``, ``_transfer``, ``_freeze`` and ``_train``. No method has a
loop of its own, so the comparison between methods stays controlled.

Resume: the engine checkpoints at the end of every phase that does work
(``checkpoint_phase_ends``: all, costly or none; none at smoke), on
SIGINT/SIGTERM, and by wall time at any step (``checkpoint_interval_s``). A checkpoint holds the
networks, optimizers, memories, every RNG, the counters, the rows so far, the
position in the schedule and the environment's own state (so it may fall in
mid-episode, see ``envs/state.py``); episode rows are always written from the
checkpointed list, so rows after the last checkpoint are rolled back on resume,
never duplicated. SIGINT and SIGTERM checkpoint at the next step and stop
(``interrupts.py``); a run in progress holds a lock (``store.RunLock``).
"""

from __future__ import annotations

import contextlib
import gc
import io
import random
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from practicecli import checkpoints, faults, interrupts, losses, store, tblog
from practicecli.config import RunSpec, to_dict
from practicecli.devices import torch_threads
from practicecli.envs import registry
from practicecli.envs.state import env_state, restore_env_state
from practicecli.errors import Interrupted, RunFailure, disk_error
from practicecli.methods import (
    Collect,
    Freeze,
    Phase,
    Practice,
    Train,
    Transfer,
    build_schedule,
    describe,
    describe_position,
    needs_practice_network,
)
from practicecli.networks import PracticeNetwork, QNetwork, set_frozen, transfer_layers
from practicecli.progress import NullReporter, Reporter
from practicecli.replay import Batch, ReplayMemory
from practicecli.schedules import epsilon as epsilon_at
from practicecli.update import DQNUpdate, Tensors, compile_wanted


def make_env(spec: RunSpec) -> gym.Env[Any, Any]:
    """The environment of a spec (``envs.registry``)."""
    return registry.make_env(spec)


@dataclass
class Counters:
    """Everything counted during a run, in its units."""

    env_step: int = 0  # RL env steps
    env_interactions: int = 0  # RL env steps + practice collection env steps
    episode: int = 0  # RL episodes finished
    rl_updates: int = 0  # DQN gradient steps
    practice_updates: int = 0  # practice gradient steps
    phase: int = 0  # index of the current phase in the schedule
    phase_progress: int = 0  # episodes, env steps or gradient steps done in the phase
    wall_s: float = 0.0  # seconds of wall time spent, over all sessions
    phase_wall_s: dict[str, float] = field(default_factory=dict)  # seconds per phase kind
    eval_episodes: int = 0  # greedy evaluation episodes finished
    stopped_early_at: int = -1  # RL env step at which the early-stopping rule fired
    best_mean: float = float("-inf")  # early stopping: best mean of the last 100 returns
    best_mean_step: int = 0  # early stopping: RL env step of that best


@dataclass
class RunResult:
    run_dir: Path
    status: str  # "done", "skipped" (already done), "locked" (another process runs it)
    episodes: int
    env_steps: int
    env_interactions: int
    wall_s: float
    final_return: float | None
    holder: str | None = None  # status "locked": who runs it


class Engine:
    """Runs one (spec, seed) to completion, resuming from a checkpoint if there is one."""

    def __init__(
        self,
        spec: RunSpec,
        seed: int,
        run_dir: Path,
        device: torch.device,
        reporter: Reporter | None = None,
        tensorboard: Path | None = None,
    ) -> None:
        self.spec = spec
        self.seed = seed
        self.run_dir = run_dir
        self.device = device
        self.reporter: Reporter = reporter or NullReporter()
        self.schedule: list[Phase] = build_schedule(spec)
        self.counters = Counters()
        practices = [i for i, p in enumerate(self.schedule) if isinstance(p, Practice)]
        self._first_practice = practices[0] if practices else -1
        self.rows: list[dict[str, Any]] = []
        self.step_rows: list[dict[str, Any]] = []
        self.tensorboard = tensorboard  # write scalars live here (tblog), or not
        self.scalars: tblog.RunScalars | None = None
        self._build()

    # -- construction ----------------------------------------------------------------
    def _build(self) -> None:
        spec, seed = self.spec, self.seed
        if self.device.type == "cpu":
            # Adam's moments of never-changing pixels decay into subnormal floats, which
            # made CPU practice steps twice as slow after ~500 steps; flush them to zero.
            torch.set_flush_denormal(True)
        torch.manual_seed(seed)
        act, rep, prc = np.random.SeedSequence(seed).spawn(3)
        self.act_rng = np.random.default_rng(act)  # ε-greedy and random actions
        self.replay_rng = np.random.default_rng(rep)  # RL minibatches
        self.practice_rng = np.random.default_rng(prc)  # practice minibatches
        self.env = make_env(spec)
        space = self.env.observation_space
        assert space.shape is not None
        self.obs_shape: tuple[int, ...] = tuple(space.shape)
        # The maze gives (H, W, C) RGB images; Atari gives (4, 84, 84) frame stacks.
        self.channels_first = registry.info(spec.env.id).channels_first
        if self.channels_first:
            c, h, w = self.obs_shape
        else:
            h, w, c = self.obs_shape
        # Δs over the whole observation, or (Atari) only its newest frame
        self.target_channels = 1 if spec.practice.target == "last_frame" else c
        self.num_actions = int(self.env.action_space.n)  # type: ignore[attr-defined]
        dev = self.device
        self.tensors = Tensors(dev, self.channels_first, spec.precision)
        self.q_net = QNetwork(c, h, w, self.num_actions).to(dev)
        self.practice_net: PracticeNetwork | None = None
        if needs_practice_network(spec):
            self.practice_net = PracticeNetwork(
                c, h, w, self.num_actions, (self.target_channels, h, w)
            ).to(dev)
        if spec.dqn.target_update_unit == "env_steps" and spec.dqn.target_update_env_steps == 1:
            # Synced after every step (Table 5.1 read literally): the target equals the
            # online network as it was before the update, so no copy is needed.
            self.target_net = self.q_net
        else:
            self.target_net = QNetwork(c, h, w, self.num_actions).to(dev)
            self.target_net.load_state_dict(self.q_net.state_dict())
            self.target_net.requires_grad_(False)
        for net in (self.q_net, self.target_net, self.practice_net):
            if net is not None:
                net.to(memory_format=torch.channels_last)
        d = spec.dqn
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
        if any(isinstance(p, Collect) for p in self.schedule):
            self.practice_memory = self._memory(spec.practice.memory_size)
        self.frozen: tuple[str, ...] = ()
        self.frozen_networks: tuple[str, ...] = ()
        self._eval_env: gym.Env[Any, Any] | None = None  # built at the first evaluation
        # The episode in progress (RL only).
        self._obs: np.ndarray | None = None
        self._ep_return = 0.0
        self._ep_length = 0
        self.update: DQNUpdate | None = None  # built at the first update
        self._env_seeded = False
        # torch threads and compile decision, fixed when the run starts (resumes keep them)
        self.arithmetic: dict[str, Any] | None = None
        self._last_ckpt = time.monotonic()
        self._ckpt_position: tuple[int, ...] | None = None
        self._checkpoints_written = 0  # in this process (for fault injection)
        self.last_checkpoint: dict[str, float] = {}  # size and seconds of the latest one
        self._session_start = time.monotonic()
        self._wall_at_start = 0.0
        self._loss_sum = {
            "rl": torch.zeros((), device=dev),
            "practice": torch.zeros((), device=dev),
        }
        self._loss_n = {"rl": 0, "practice": 0}

    def _memory(self, capacity: int) -> ReplayMemory:
        return ReplayMemory.for_observations(capacity, self.obs_shape, self.channels_first)

    # -- the schedule ----------------------------------------------------------------
    def run(self) -> RunResult:
        self._maybe_resume()
        if self.tensorboard is not None:
            self.scalars = tblog.RunScalars(self.tensorboard / tblog.name_of(self.spec, self.seed))
            self.scalars.catch_up(self.rows, self.step_rows)
        if self.arithmetic is None:  # a new run: what it computes with, for good
            self.arithmetic = {
                "torch_threads": torch.get_num_threads(),
                "compile": self.compile_wanted(),
            }
        threads = int(self.arithmetic["torch_threads"])
        if threads != torch.get_num_threads():
            self.reporter.note(
                f"{self.run_dir.name}: resumes with the {threads} torch thread(s) it started "
                f"with, not {torch.get_num_threads()} (rows depend on the thread count)"
            )
        compiled = bool(self.arithmetic["compile"])
        if compiled != compile_wanted(self.spec):
            self.reporter.note(
                f"{self.run_dir.name}: resumes with the DQN update "
                f"{'compiled' if compiled else 'eager'} as it started (compile={self.spec.compile})"
            )
        with torch_threads(threads):
            return self._run()

    def _run(self) -> RunResult:
        if self.counters.phase == 0 and self.counters.phase_progress == 0:
            self._snapshot("initial")  # the networks as initialised (claim 7's reference)
        self._write_manifest("running")
        n = len(self.schedule)
        while self.counters.phase < n and self.counters.stopped_early_at < 0:
            i = self.counters.phase
            phase = self.schedule[i]
            t0 = time.monotonic()
            self._run_phase(i, phase)
            kind = type(phase).__name__.lower()
            spent = self.counters.phase_wall_s
            spent[kind] = spent.get(kind, 0.0) + time.monotonic() - t0
            self.counters.phase += 1
            self.counters.phase_progress = 0
            if i == self._first_practice:
                self._snapshot("after_initial_practice")
            if i < n - 1 and self._checkpoint_after(i, phase):
                self._checkpoint()
            self._safe_point()
        self._snapshot("final")
        self._finish()
        train = self._train_returns()
        last = train[-max(1, len(train) // 10) :]
        return RunResult(
            run_dir=self.run_dir,
            status="done",
            episodes=self.counters.episode,
            env_steps=self.counters.env_step,
            env_interactions=self.counters.env_interactions,
            wall_s=self._wall(),
            final_return=float(np.mean(last)) if last else None,
        )

    def close(self) -> None:
        """Free everything the run holds (networks, optimizers, memories, environments,
        compiled graphs), so that a process running many runs, one after another, does
        not keep them: the update's bound methods (``update.fns``) form a reference
        cycle that only the cyclic collector frees, and dynamo's caches keep compiled
        graphs (and through them the networks) until reset. The engine is unusable after."""
        scalars = self.__dict__.get("scalars")
        if scalars is not None:
            scalars.close()
        for env in (self.__dict__.get("env"), self.__dict__.get("_eval_env")):
            if env is not None:
                with contextlib.suppress(Exception):
                    env.close()
        update = self.__dict__.get("update")
        if update is not None:
            update.close()
        self.__dict__.clear()
        gc.collect()

    def _checkpoint_after(self, index: int, phase: Phase) -> bool:
        mode = self.spec.checkpoint_phase_ends
        costly = isinstance(phase, Collect) or index == self._first_practice
        if mode == "costly":
            return costly
        return mode == "all" and (costly or isinstance(phase, (Practice, Train)))

    def _run_phase(self, index: int, phase: Phase) -> None:
        n = len(self.schedule)
        name = describe(phase)
        done = self.counters.phase_progress  # a resumed phase starts where it stopped
        if isinstance(phase, Collect):
            self.reporter.phase_started(index, n, name, phase.transitions, "steps", done)
            self._collect(phase)
        elif isinstance(phase, Practice):
            self.reporter.phase_started(index, n, name, phase.grad_steps, "updates", done)
            self._practice(phase)
        elif isinstance(phase, Transfer):
            self.reporter.phase_started(index, n, name, 0, "")
            self._transfer(phase)
        elif isinstance(phase, Freeze):
            self.reporter.phase_started(index, n, name, 0, "")
            self._freeze(phase)
        else:
            unit = "episodes" if phase.unit == "episodes" else "steps"
            self.reporter.phase_started(index, n, name, phase.amount, unit, done)
            self._train(phase)

    # -- phase kinds -----------------------------------------------------------------
    def _collect(self, phase: Collect) -> None:
        """Random actions; (s, a, s') into the practice memory; counts as interactions."""
        assert self.practice_memory is not None
        env, mem, c = self.env, self.practice_memory, self.counters
        if self._obs is None:
            self._obs = self._reset_env()
        while c.phase_progress < phase.transitions:
            action = int(self.act_rng.integers(self.num_actions))
            nxt, _, term, trunc, info = env.step(action)
            over = game_over(term, trunc, info)
            mem.add(self._obs, action, 0.0, nxt, bool(term), bool(trunc), over)
            c.env_interactions += 1
            c.phase_progress += 1
            self._obs = self._reset_env() if over else np.asarray(nxt)
            self.reporter.advance()
            force = faults.hit("collect", c.env_interactions)
            if c.phase_progress < phase.transitions:
                self._safe_point(force)
        self._obs = None  # RL training starts from a fresh episode

    def _practice(self, phase: Practice) -> None:
        """Adam on MSE(f(s)[a], Δs) (Eq. 3.1); the reward of a shared replay is ignored."""
        net, opt = self.practice_net, self.practice_opt
        assert net is not None and opt is not None
        memory = self.practice_memory if phase.memory == "practice_memory" else self.replay
        assert memory is not None
        cfg = self.spec.practice
        if len(memory) == 0:
            raise RunFailure("practice memory is empty: nothing to practice on")
        c = self.counters
        while c.phase_progress < phase.grad_steps:
            batch = memory.sample(cfg.batch_size, self.practice_rng)
            loss = self.practice_loss(batch)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            c.practice_updates += 1
            c.phase_progress += 1
            self._log_loss("practice", loss, c.practice_updates, np.nan)
            self.reporter.advance()
            force = faults.hit("practice", c.practice_updates)
            if c.phase_progress < phase.grad_steps:
                self._safe_point(force)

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

    def _transfer(self, phase: Transfer) -> None:
        nets = {"q": self.q_net, "practice": self.practice_net}
        src, dst = nets[phase.source], nets[phase.dest]
        assert src is not None and dst is not None
        transfer_layers(src, dst, phase.layers)
        if dst is self.q_net and self.target_net is not self.q_net:
            self.target_net.load_state_dict(self.q_net.state_dict())

    def _freeze(self, phase: Freeze) -> None:
        self.frozen = tuple(dict.fromkeys(self.frozen + phase.layers))
        self.frozen_networks = tuple(dict.fromkeys(self.frozen_networks + phase.networks))
        nets = {"q": self.q_net, "practice": self.practice_net}
        for name in phase.networks:
            net = nets[name]
            if net is not None:
                set_frozen(net, phase.layers)

    def _train(self, phase: Train) -> None:
        """DQN: ε-greedy acting, replay, Huber TD updates, target sync."""
        c, d = self.counters, self.spec.dqn
        env = self.env
        while c.phase_progress < phase.amount:
            if self._obs is None:
                self._obs = self._reset_env()
                self._ep_return, self._ep_length = 0.0, 0
            eps = epsilon_at(d.epsilon, c.episode, c.env_step)
            action = self.act(self._obs, eps)
            nxt, reward, term, trunc, info = env.step(action)
            over = game_over(term, trunc, info)  # Atari: a lost life ends no game
            self.replay.add(self._obs, action, float(reward), nxt, bool(term), bool(trunc), over)
            c.env_step += 1
            c.env_interactions += 1
            self._ep_return += float(info.get("raw_reward", reward))  # the game's score
            self._ep_length += 1
            if len(self.replay) >= d.learning_starts and c.env_step % d.train_every == 0:
                loss = self.dqn_update(self.replay.sample(d.batch_size, self.replay_rng))
                self._log_loss("rl", loss, c.rl_updates, eps)
            if (
                self.target_net is not self.q_net
                and d.target_update_unit == "env_steps"
                and c.env_step % d.target_update_env_steps == 0
            ):
                self._sync_target()
            if phase.unit == "env_steps":
                c.phase_progress += 1
                self.reporter.advance()
            if over:
                self._end_episode(eps, bool(term))
                if d.target_update_unit == "episodes" and c.episode % d.target_update_episodes == 0:
                    self._sync_target()
                ev = self.spec.eval
                if ev.every_episodes and c.episode % ev.every_episodes == 0:
                    self._evaluate()
                if phase.unit == "episodes":
                    c.phase_progress += 1
                    self.reporter.advance()
                if self._should_stop_early():
                    c.stopped_early_at = c.env_step
                    return
            else:
                self._obs = np.asarray(nxt)
            force = faults.hit("train", c.env_step)
            if c.phase_progress < phase.amount:
                self._safe_point(force)

    def _train_returns(self, last: int | None = None) -> list[float]:
        """Returns of the training episodes (not the greedy evaluations), the ``last`` ones."""
        out: list[float] = []
        for r in reversed(self.rows):
            if last is not None and len(out) == last:
                break
            if r.get("kind", "train") == "train":
                out.append(r["return"])
        return out[::-1]

    def _sync_target(self) -> None:
        self.target_net.load_state_dict(self.q_net.state_dict())

    def _evaluate(self) -> None:
        """``eval.episodes`` greedy episodes (ε = 0) on a second environment instance:
        nothing is stored or trained on, no RNG of training is drawn, and each episode
        starts from a reset seeded by (run seed, evaluation index), so an evaluation
        needs no checkpointed state. Their steps count as interactions, not RL steps."""
        if self._eval_env is None:
            self._eval_env = make_env(self.spec)
        env, c = self._eval_env, self.counters
        for _ in range(self.spec.eval.episodes):
            seed = int(np.random.SeedSequence([self.seed, c.eval_episodes]).generate_state(1)[0])
            obs, _ = env.reset(seed=seed)
            total, length, term = 0.0, 0, False
            while True:
                with torch.inference_mode(), self.tensors.autocast():
                    q = self.q_net(self.tensors.to_input(np.asarray(obs)[None]))
                obs, reward, term, trunc, info = env.step(int(q.argmax(dim=1).item()))
                total += float(info.get("raw_reward", reward))
                length += 1
                c.env_interactions += 1
                if game_over(term, trunc, info):
                    break
            c.eval_episodes += 1
            row = self._row(c.episode, total, length, 0.0, bool(term), "eval")
            self.rows.append(row)
            if self.scalars is not None:
                self.scalars.episode(row)

    def _should_stop_early(self) -> bool:
        """The plateau rule: no new best 100-episode mean for ``patience`` RL steps."""
        s, c = self.spec.schedule, self.counters
        returns = self._train_returns(last=100) if s.early_stop != "off" else []
        if len(returns) < 100:
            return False
        mean = float(np.mean(returns))
        if mean > c.best_mean + s.early_stop_min_delta:
            c.best_mean, c.best_mean_step = mean, c.env_step
            return False
        return c.env_step - c.best_mean_step >= s.early_stop_patience

    def act(self, obs: np.ndarray, eps: float) -> int:
        """ε-greedy: the random draw comes first, so the RNG stream is the same either way."""
        if self.act_rng.random() < eps:
            return int(self.act_rng.integers(self.num_actions))
        with torch.inference_mode(), self.tensors.autocast():
            q = self.q_net(self.tensors.to_input(np.asarray(obs)[None]))
        return int(q.argmax(dim=1).item())

    def dqn_update(self, batch: Batch) -> torch.Tensor:
        """One DQN gradient step on a minibatch (``update.DQNUpdate``); the loss."""
        if self.update is None:  # compiled or eager, as the run started
            self.update = DQNUpdate(
                self.q_net, self.target_net, self.rl_opt, self.spec.dqn, self.tensors,
                self.compile_wanted(), self.spec.compile, self.reporter.note,
            )  # fmt: skip
        loss = self.update(batch)
        self.counters.rl_updates += 1
        return loss

    def compile_wanted(self) -> bool:
        """Whether the update is compiled: decided when the run starts and kept through
        every resume (compiled and eager arithmetic differ in the last bits)."""
        if self.arithmetic is not None:
            return bool(self.arithmetic["compile"])
        return compile_wanted(self.spec)

    # -- episodes and logs ----------------------------------------------------------
    def _reset_env(self) -> np.ndarray:
        if not self._env_seeded:
            obs, _ = self.env.reset(seed=self.seed)
            self._env_seeded = True
        else:
            obs, _ = self.env.reset()
        return np.asarray(obs)

    def _end_episode(self, eps: float, terminated: bool) -> None:
        c = self.counters
        row = self._row(c.episode, self._ep_return, self._ep_length, eps, terminated, "train")
        self.rows.append(row)
        c.episode += 1
        self._obs = None
        self.reporter.episode_done(row)
        if self.scalars is not None:
            self.scalars.episode(row)

    def _row(
        self, episode: int, ret: float, length: int, eps: float, terminated: bool, kind: str
    ) -> dict[str, Any]:
        """One episode row (store.EPISODE_SCHEMA)."""
        c = self.counters
        return {
            "env": self.spec.env.id,
            "method": self.spec.method,
            "config_hash": self.spec.config_hash,
            "seed": self.seed,
            "episode": episode,
            "env_step": c.env_step,
            "env_interactions": c.env_interactions,
            "return": ret,
            "length": length,
            "epsilon": eps,
            "phase": c.phase,
            "terminated": terminated,
            "reading": self.spec.reading,
            "kind": kind,
        }

    def _log_loss(self, kind: str, loss: torch.Tensor, grad_step: int, eps: float) -> None:
        self._loss_sum[kind] += loss.detach().float()
        self._loss_n[kind] += 1
        if self._loss_n[kind] >= self.spec.log_interval:
            mean = float(self._loss_sum[kind].item()) / self._loss_n[kind]
            if not np.isfinite(mean):
                raise RunFailure(
                    f"run {self.run_dir.name}: the {kind} loss became {mean} at gradient step "
                    f"{grad_step}; stopped (the last good checkpoint is kept)"
                )
            step_row = {
                "kind": kind,
                "phase": self.counters.phase,
                "env_step": self.counters.env_step,
                "grad_step": grad_step,
                "loss": mean,
                "epsilon": eps,
            }
            self.step_rows.append(step_row)
            if self.scalars is not None:
                self.scalars.loss(step_row)
            self._loss_sum[kind].zero_()
            self._loss_n[kind] = 0

    # -- files -----------------------------------------------------------------------
    def _wall(self) -> float:
        return self._wall_at_start + time.monotonic() - self._session_start

    def _manifest(self, status: str, error: str | None = None) -> dict[str, Any]:
        c = self.counters
        return {
            "schema_version": store.SCHEMA_VERSION,
            "run_id": self.run_dir.name,
            "env": self.spec.env.id,
            "method": self.spec.method,
            "config_hash": self.spec.config_hash,
            "profile": self.spec.profile,
            "reading": self.spec.reading,
            "seed": self.seed,
            "status": status,
            "error": error,
            "spec": to_dict(self.spec),
            "schedule": [describe(p) for p in self.schedule],
            "counters": asdict(c),
            "device": str(self.device),
            "torch_threads": torch.get_num_threads(),  # the CPU kernels' summation order
            "arithmetic": self.arithmetic,  # threads and compile, as the run started
            "versions": store.versions(),
            "git_commit": store.git_commit(),
            "wall_s": round(self._wall(), 3),
            "last_checkpoint": self.last_checkpoint,
            "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }

    def _write_manifest(self, status: str, error: str | None = None) -> None:
        store.write_json(self.run_dir / store.MANIFEST, self._manifest(status, error))

    def write_failure(self, error: str) -> None:
        with contextlib.suppress(OSError):
            self._write_manifest("failed", error)

    def _write_rows(self) -> None:
        store.write_table(self.run_dir / store.EPISODES, self.rows, store.EPISODE_SCHEMA)
        store.write_table(self.run_dir / store.STEPS, self.step_rows, store.STEP_SCHEMA)

    def _snapshot(self, name: str) -> None:
        """Torso weights of both networks (what the activation figures read)."""
        snap: dict[str, Any] = {"q": self.q_net.torso.state_dict()}
        if self.practice_net is not None:
            snap["practice"] = self.practice_net.torso.state_dict()
        snap["counters"] = asdict(self.counters)
        buf = io.BytesIO()
        torch.save(snap, buf)
        store.write_bytes(self.run_dir / store.SNAPSHOTS / f"{name}.pt", buf.getvalue())

    def _needs_practice_later(self) -> bool:
        return any(isinstance(p, Practice) for p in self.schedule[self.counters.phase :])

    def _practice_net_used_later(self) -> bool:
        """A practice phase, or a transfer out of the practice network, is still to come."""
        return any(
            isinstance(p, Practice) or (isinstance(p, Transfer) and p.source == "practice")
            for p in self.schedule[self.counters.phase :]
        )

    def state_dict(self) -> dict[str, Any]:
        keep_practice = self._practice_net_used_later()
        state: dict[str, Any] = {
            "run_id": self.run_dir.name,
            "config_hash": self.spec.config_hash,
            "counters": asdict(self.counters),
            "rows": self.rows,
            "step_rows": self.step_rows,
            "q_net": self.q_net.state_dict(),
            "rl_opt": self.rl_opt.state_dict(),
            "frozen": self.frozen,
            "frozen_networks": self.frozen_networks,
            "arithmetic": self.arithmetic,
            "loss_acc": {k: (float(v.item()), self._loss_n[k]) for k, v in self._loss_sum.items()},
            "replay": checkpoints.as_tensors(self.replay.state_dict()),
            "rng": {
                "act": self.act_rng.bit_generator.state,
                "replay": self.replay_rng.bit_generator.state,
                "practice": self.practice_rng.bit_generator.state,
                "torch": torch.get_rng_state(),
                "python": random.getstate(),  # unused by the engine; kept for extensions
                "env": self.env.unwrapped.np_random.bit_generator.state,
                "env_seeded": self._env_seeded,
            },
            # The environment's own state (agent, frame stack, emulator) and the
            # episode in progress: a checkpoint may fall in mid-episode.
            "env_state": env_state(self.env) if self._env_seeded else None,
            "episode": None
            if self._obs is None
            else {"obs": self._obs.copy(), "return": self._ep_return, "length": self._ep_length},
        }
        if self.target_net is not self.q_net:
            state["target_net"] = self.target_net.state_dict()
        if self.practice_net is not None and keep_practice:
            assert self.practice_opt is not None
            state["practice_net"] = self.practice_net.state_dict()
            state["practice_opt"] = self.practice_opt.state_dict()
        if self.practice_memory is not None and self._needs_practice_later():
            state["practice_memory"] = checkpoints.as_tensors(self.practice_memory.state_dict())
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.counters = Counters(**state["counters"])
        self.arithmetic = state.get("arithmetic")
        self.rows = list(state["rows"])
        self.step_rows = list(state["step_rows"])
        if state["frozen"]:
            nets = tuple(state.get("frozen_networks") or ("q", "practice"))
            self._freeze(Freeze(tuple(state["frozen"]), nets))
        self.q_net.load_state_dict(state["q_net"])
        self.rl_opt.load_state_dict(state["rl_opt"])
        if "target_net" in state:
            self.target_net.load_state_dict(state["target_net"])
        if "practice_net" in state and self.practice_net is not None:
            assert self.practice_opt is not None
            self.practice_net.load_state_dict(state["practice_net"])
            self.practice_opt.load_state_dict(state["practice_opt"])
        self.replay.load_state_dict(state["replay"])
        for k, (total, n) in state["loss_acc"].items():
            self._loss_sum[k].fill_(total)
            self._loss_n[k] = n
        if "practice_memory" in state and self.practice_memory is not None:
            self.practice_memory.load_state_dict(state["practice_memory"])
        rng = state["rng"]
        self.act_rng.bit_generator.state = rng["act"]
        self.replay_rng.bit_generator.state = rng["replay"]
        self.practice_rng.bit_generator.state = rng["practice"]
        torch.set_rng_state(rng["torch"])
        if "python" in rng:
            random.setstate(rng["python"])
        self.env.unwrapped.np_random.bit_generator.state = rng["env"]
        self._env_seeded = bool(rng["env_seeded"])
        if state.get("env_state") is not None:
            restore_env_state(self.env, state["env_state"])
        episode = state.get("episode")
        if episode is not None:
            self._obs = np.asarray(episode["obs"]).copy()
            self._ep_return, self._ep_length = float(episode["return"]), int(episode["length"])
        self._wall_at_start = self.counters.wall_s

    def _position(self) -> tuple[int, ...]:
        c = self.counters
        return (c.phase, c.phase_progress, c.env_interactions, c.practice_updates, c.episode)

    def where(self) -> str:
        """The position in the schedule, in words (for messages and ``status``)."""
        return describe_position(self.schedule, self.counters.phase, self.counters.phase_progress)

    def _check_finite(self) -> None:
        """Never checkpoint a diverged run: the last good checkpoint stays the last one."""
        for kind, total in self._loss_sum.items():
            if self._loss_n[kind] and not bool(torch.isfinite(total)):
                raise RunFailure(
                    f"run {self.run_dir.name}: the {kind} loss became {float(total.item())} "
                    f"before {self.where()}; stopped (the last good checkpoint is kept)"
                )
        nets = {"Q": self.q_net, "practice": self.practice_net}
        for label, net in nets.items():
            if net is not None and not all(bool(torch.isfinite(p).all()) for p in net.parameters()):
                raise RunFailure(
                    f"run {self.run_dir.name}: the {label} network's weights are not finite "
                    f"at {self.where()}; stopped (the last good checkpoint is kept)"
                )

    def _checkpoint(self) -> None:
        """Write the checkpoint (``checkpoints.write``: atomic, checksummed, the previous
        one kept), then the rows and the manifest."""
        if self._position() == self._ckpt_position:
            return  # nothing new since the last one (a signal right after a phase end)
        self._check_finite()
        self.counters.wall_s = self._wall()
        self._checkpoints_written += 1
        self.last_checkpoint = checkpoints.write(
            self.run_dir, self.state_dict(), self._checkpoints_written
        )
        self._write_rows()
        self._write_manifest("running")
        self._last_ckpt = time.monotonic()
        self._ckpt_position = self._position()

    def _safe_point(self, force: bool = False) -> None:
        """Between two steps: stop on a signal, or checkpoint when the interval is up."""
        signum = interrupts.pending()
        if signum is not None:
            self._checkpoint()
            self._write_manifest("interrupted", f"{interrupts.name(signum)} at {self.where()}")
            where = f"{self.run_dir.name} checkpointed at {self.where()}"
            raise Interrupted(
                signum,
                f"interrupted by {interrupts.name(signum)}: {where}; rerun the same command "
                "to resume",
                checkpointed=where,
            )
        if force or time.monotonic() - self._last_ckpt >= self.spec.checkpoint_interval_s:
            self._checkpoint()

    def _maybe_resume(self) -> None:
        for name in checkpoints.NAMES:
            state, why = checkpoints.load(self.run_dir / name, self.spec.config_hash)
            if why is not None:
                self.reporter.note(f"warning: {self.run_dir / name} not used: {why}")
            if state is not None:
                self.load_state_dict(state)
                self._ckpt_position = self._position()
                self.reporter.note(f"resuming {self.run_dir.name} from {name} at {self.where()}")
                return
        if self.rows or (self.run_dir / store.EPISODES).exists():
            self.reporter.note(f"warning: {self.run_dir.name}: no usable checkpoint; starting over")

    def _finish(self) -> None:
        self.counters.wall_s = self._wall()
        if self.scalars is not None:
            self.scalars.flush()
        self._write_rows()
        self._write_manifest("done")
        checkpoints.remove(self.run_dir)


def game_over(terminated: Any, truncated: Any, info: dict[str, Any]) -> bool:
    """Whether the environment must be reset: Atari's ``info`` tells a lost life
    (terminal for the learner only) from the end of the game."""
    if truncated:
        return True
    return bool(info.get("game_over", terminated))


def _skip_if_done(results: store.Store, run_dir: Path) -> RunResult | None:
    manifest = results.read_manifest(run_dir)
    if manifest is None or manifest.get("status") != "done":
        return None
    return RunResult(
        run_dir=run_dir,
        status="skipped",
        episodes=manifest["counters"]["episode"],
        env_steps=manifest["counters"]["env_step"],
        env_interactions=manifest["counters"]["env_interactions"],
        wall_s=float(manifest.get("wall_s", 0.0)),
        final_return=None,
    )


def run_one(
    spec: RunSpec,
    seed: int,
    results: store.Store,
    device: torch.device,
    reporter: Reporter | None = None,
    wait: bool = False,
    tensorboard: Path | None = None,
) -> RunResult:
    """Run (or skip, or resume) one run in the store, holding its lock.

    A run another process holds is skipped (status ``locked``) or, with ``wait``,
    waited for; a finished run is skipped.
    """
    run_dir = results.run_dir(spec, seed)
    done = _skip_if_done(results, run_dir)
    if done is not None:
        return done
    lock = store.RunLock(run_dir)
    if not lock.acquire():
        holder = store.describe_holder(lock.holder() or {})
        if not wait:
            return RunResult(run_dir, "locked", 0, 0, 0, 0.0, None, holder=holder)
        (reporter or NullReporter()).note(f"{run_dir.name} is being run by {holder}; waiting")
        lock.acquire(wait=True)
    try:
        done = _skip_if_done(results, run_dir)  # the other process may have finished it
        if done is not None:
            return done
        store.remove_partial_files(run_dir)  # writes a kill cut short
        engine = Engine(spec, seed, run_dir, device, reporter, tensorboard)
        try:
            return engine.run()
        except RunFailure as exc:
            engine.write_failure(str(exc))
            raise
        except OSError as exc:
            message = disk_error(exc, run_dir)
            engine.write_failure(message)
            raise RunFailure(message) from None
        finally:
            engine.close()
    finally:
        lock.release()
