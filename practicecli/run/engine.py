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
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from practicecli.agent.learner import Learner
from practicecli.agent.schedules import epsilon as epsilon_at
from practicecli.agent.update import arithmetic, arithmetic_notes, compile_wanted
from practicecli.envs import registry
from practicecli.envs.state import env_state, restore_env_state
from practicecli.errors import Diverged, RunFailure
from practicecli.results import integrity, provenance, store
from practicecli.results.rows import Counters
from practicecli.run import checkpoints, faults
from practicecli.run.devices import torch_threads
from practicecli.run.evaluation import Evaluator
from practicecli.run.measured import measured_rates
from practicecli.run.progress import NullReporter, Reporter
from practicecli.run.records import RunRecords
from practicecli.specs.config import RunSpec
from practicecli.specs.methods import (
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
    size,
)


class Engine:
    """Runs one (spec, seed) to completion, resuming from a checkpoint if there is one.

    The agent (networks, optimizers, memories, RNGs) is ``self.learner``, the rows
    ``self.records``, the run directory ``self.files``; the engine holds the
    environment, the schedule, the counters and the episode in progress.
    """

    def __init__(
        self,
        spec: RunSpec,
        seed: int,
        run_dir: Path | store.RunDir,
        device: torch.device,
        reporter: Reporter | None = None,
        tensorboard: Path | None = None,
    ) -> None:
        self.spec, self.seed, self.device = spec, seed, device
        self.files = store.RunDir(run_dir)
        self.run_dir = self.files.path
        self.reporter: Reporter = reporter or NullReporter()
        self.schedule: tuple[Phase, ...] = build_schedule(spec)
        self.counters = Counters()
        practices = [i for i, p in enumerate(self.schedule) if isinstance(p, Practice)]
        self._first_practice = practices[0] if practices else -1
        self.tensorboard = tensorboard  # write scalars live here (tblog), or not
        if device.type == "cpu":
            # Adam's moments of never-changing pixels decay into subnormal floats, which
            # made CPU practice steps twice as slow after ~500 steps; flush them to zero.
            torch.set_flush_denormal(True)
        torch.manual_seed(seed)
        self.env = registry.make_env(spec)
        shape = self.env.observation_space.shape
        assert shape is not None
        # The maze gives (H, W, C) RGB images; Atari gives (4, 84, 84) frame stacks.
        self.learner = Learner(
            spec, seed, tuple(shape), registry.info(spec.env.id).channels_first,
            int(self.env.action_space.n), device,  # type: ignore[attr-defined]
            practice_network=needs_practice_network(spec),
            practice_memory=any(isinstance(p, Collect) for p in self.schedule),
        )  # fmt: skip
        self.records = RunRecords(spec, seed, device)
        self.evaluator = Evaluator(spec, seed, self.learner, self.records)
        # The episode in progress (RL only).
        self._obs: np.ndarray | None = None
        self._ep_return = 0.0
        self._ep_length = 0
        self._env_seeded = False
        # torch threads and compile decision, fixed when the run starts (resumes keep them)
        self.arithmetic: dict[str, Any] | None = None
        self.ckpt = checkpoints.Checkpointer(
            self, spec.config_hash, spec.checkpoint_interval_s, self.reporter.note
        )
        self._session_start = time.monotonic()
        self._wall_at_start = 0.0
        self._mark = 0.0  # the run's wall time when phase seconds were last counted

    # -- the schedule ----------------------------------------------------------------
    def run(self) -> float | None:
        """Run (or resume) to the end; the mean training return of the last 10% of episodes."""
        if not self.ckpt.resume() and (self.records.rows or self.files.has_rows()):
            self.reporter.note(f"warning: {self.run_dir.name}: no usable checkpoint; starting over")
        if self.tensorboard is not None:
            self.records.open_tensorboard(self.tensorboard)
        self.records.sessions.append(provenance.session(self.counters.wall_s, str(self.device)))
        if self.arithmetic is None:  # a new run: what it computes with, for good
            self.arithmetic = arithmetic(torch.get_num_threads(), self.compile_wanted())
        for note in arithmetic_notes(self.arithmetic, self.spec, self.run_dir.name):
            self.reporter.note(note)
        threads = int(self.arithmetic["torch_threads"])
        with torch_threads(threads):
            return self._run()

    def _run(self) -> float | None:
        if self.counters.phase == 0 and self.counters.phase_progress == 0:
            self._snapshot("initial")  # the networks as initialised (claim 7's reference)
        self._record_status("running")
        n = len(self.schedule)
        while self.counters.phase < n and self.counters.stopped_early_at < 0:
            i = self.counters.phase
            phase = self.schedule[i]
            self._run_phase(i, phase)
            self._mark = self.counters.charge(self.schedule, self._wall(), self._mark)
            self.counters.phase += 1
            self.counters.phase_progress = 0
            if i == self._first_practice:
                self._snapshot("after_initial_practice")
            if i < n - 1 and self._saves_after(i, phase):
                self.ckpt.checkpoint()  # its writing is the ended phase's cost
                self._mark = self.counters.charge(self.schedule, self._wall(), self._mark, i)
            self.ckpt.safe_point()
        self.evaluator.final(
            self.counters, len(self.schedule), self.reporter.note, self.run_dir.name
        )
        self._snapshot("final")
        self._finish()
        train = self.records.train_returns()
        last = train[-max(1, len(train) // 10) :]
        return float(np.mean(last)) if last else None

    def close(self) -> None:
        """Free everything the run holds, so that a process running many runs one after
        another does not keep them (the update's bound methods form a reference cycle
        only the cyclic collector frees). The engine is unusable after."""
        for part in (self.__dict__.get("records"), self.__dict__.get("learner"),
                     self.__dict__.get("evaluator")):  # fmt: skip
            if part is not None:
                part.close()
        for env in (self.__dict__.get("env"),):
            if env is not None:
                with contextlib.suppress(Exception):
                    env.close()
        self.__dict__.clear()
        gc.collect()

    def _saves_after(self, index: int, phase: Phase) -> bool:
        mode = self.spec.checkpoint_phase_ends
        costly = isinstance(phase, Collect) or index == self._first_practice
        if mode == "costly":
            return costly
        return mode == "all" and (costly or isinstance(phase, (Practice, Train)))

    def _run_phase(self, index: int, phase: Phase) -> None:
        done = self.counters.phase_progress  # a resumed phase starts where it stopped
        amount, unit = size(phase)
        self.reporter.phase_started(index, len(self.schedule), describe(phase), amount, unit, done)
        if isinstance(phase, Collect):
            self._collect(phase)
        elif isinstance(phase, Practice):
            self._practice(phase)
        elif isinstance(phase, Transfer):
            self.learner.transfer(phase.source, phase.dest, phase.layers)
        elif isinstance(phase, Freeze):
            self.learner.freeze(phase.layers, phase.networks)
        else:
            self._train(phase)

    # -- phase kinds -----------------------------------------------------------------
    def _collect(self, phase: Collect) -> None:
        """Random actions; (s, a, s') into the practice memory; counts as interactions."""
        mem, c = self.learner.practice_memory, self.counters
        assert mem is not None
        if self._obs is None:
            self._obs = self._reset_env()
        while c.phase_progress < phase.transitions:
            action = self.learner.random_action()
            nxt, _, term, trunc, info = self.env.step(action)
            over = registry.game_over(term, trunc, info)
            mem.add(self._obs, action, 0.0, nxt, bool(term), bool(trunc), over)
            c.env_interactions += 1
            c.phase_progress += 1
            self._obs = self._reset_env() if over else np.asarray(nxt)
            self.reporter.advance()
            force = faults.hit("collect", c.env_interactions)
            if c.phase_progress < phase.transitions:
                self.ckpt.safe_point(force)
        self._obs = None  # RL training starts from a fresh episode

    def _practice(self, phase: Practice) -> None:
        """Adam on MSE(f(s)[a], Δs) (Eq. 3.1); the reward of a shared replay is ignored."""
        learner = self.learner
        memory = learner.practice_memory if phase.memory == "practice_memory" else learner.replay
        assert memory is not None
        if len(memory) == 0:
            raise RunFailure("practice memory is empty: nothing to practice on")
        c = self.counters
        while c.phase_progress < phase.grad_steps:
            loss = learner.practice_step(memory)
            c.practice_updates += 1
            c.phase_progress += 1
            self._log_loss("practice", loss, c.practice_updates, np.nan)
            self.reporter.advance()
            force = faults.hit("practice", c.practice_updates)
            if c.phase_progress < phase.grad_steps:
                self.ckpt.safe_point(force)

    def _train(self, phase: Train) -> None:
        """DQN: ε-greedy acting, replay, Huber TD updates, target sync."""
        c, d, learner = self.counters, self.spec.dqn, self.learner
        env, replay = self.env, learner.replay
        while c.phase_progress < phase.amount:
            if self._obs is None:
                self._obs = self._reset_env()
                self._ep_return, self._ep_length = 0.0, 0
            eps = epsilon_at(d.epsilon, c.episode, c.env_step)
            action = learner.act(self._obs, eps)
            nxt, reward, term, trunc, info = env.step(action)
            over = registry.game_over(term, trunc, info)  # Atari: a lost life ends no game
            replay.add(self._obs, action, float(reward), nxt, bool(term), bool(trunc), over)
            c.env_step += 1
            c.env_interactions += 1
            self._ep_return += float(info.get("raw_reward", reward))  # the game's score
            self._ep_length += 1
            if len(replay) >= d.learning_starts and c.env_step % d.train_every == 0:
                loss = self.dqn_update(learner.rl_batch())
                self._log_loss("rl", loss, c.rl_updates, eps)
            if (
                learner.has_target_copy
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
                    self.evaluator.periodic(self.counters)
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
                self.ckpt.safe_point(force)

    def _sync_target(self) -> None:
        self.learner.sync_target()

    def _should_stop_early(self) -> bool:
        """The plateau rule: no new best 100-episode mean for ``patience`` RL steps."""
        s, c = self.spec.schedule, self.counters
        returns = self.records.train_returns(last=100) if s.early_stop != "off" else []
        if len(returns) < 100:
            return False
        mean = float(np.mean(returns))
        if mean > c.best_mean + s.early_stop_min_delta:
            c.best_mean, c.best_mean_step = mean, c.env_step
            return False
        return c.env_step - c.best_mean_step >= s.early_stop_patience

    def dqn_update(self, batch: Any) -> torch.Tensor:
        """One DQN gradient step, compiled or eager as the run started; the loss."""
        loss = self.learner.dqn_update(batch, self.compile_wanted(), self.reporter.note)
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
        """The first reset is seeded by the run's seed; later ones continue its RNG."""
        obs, _ = self.env.reset(seed=None if self._env_seeded else self.seed)
        self._env_seeded = True
        return np.asarray(obs)

    def _end_episode(self, eps: float, terminated: bool) -> None:
        c, ret, length = self.counters, self._ep_return, self._ep_length
        row = self.records.episode_row(c, ret, length, eps, terminated, "train")
        self.records.add_episode(row)
        c.episode += 1
        self._obs = None
        self.reporter.episode_done(row)

    def _log_loss(self, kind: str, loss: torch.Tensor, grad_step: int, eps: float) -> None:
        self.records.log_loss(kind, loss, grad_step, eps, self.counters, self.run_dir.name)

    # -- files -----------------------------------------------------------------------
    def _wall(self) -> float:
        return self._wall_at_start + time.monotonic() - self._session_start

    def manifest(self, status: str, error: str | None = None) -> store.Manifest:
        s, wall = self.spec, self._wall()
        return store.Manifest(
            run_id=self.run_dir.name, env=s.env.id, method=s.arm, seed=self.seed,
            config_hash=s.config_hash, status=status, error=error, spec=s,
            counters=self.counters.copy(), profile=s.profile, reading=s.reading,
            schedule=[describe(p) for p in self.schedule], device=str(self.device),
            torch_threads=torch.get_num_threads(),  # the CPU kernels' summation order
            arithmetic=self.arithmetic,  # threads and compile, as the run started
            versions=provenance.versions(), git_commit=provenance.git_commit(),
            wall_s=round(wall, 3), checkpoint_stats=self.ckpt.last, updated=provenance.now(),
            sessions=provenance.sessions_with_wall(self.records.sessions, wall),
        )  # fmt: skip

    def _record_status(self, status: str, error: str | None = None) -> None:
        self.files.record(self.manifest(status, error))

    def write_failure(self, error: str) -> None:
        with contextlib.suppress(OSError):
            self._record_status("failed", error)

    def _snapshot(self, name: str) -> None:
        """Torso weights of both networks (what the activation figures read)."""
        counters = self.counters.to_json()
        self.files.write_snapshot(name, self.learner.snapshot({"counters": counters}))

    def state(self) -> checkpoints.RunState:
        """The learner's state, the rows, and the run's own: counters, the arithmetic
        it started with, the environment in mid-episode (a checkpoint may fall there)."""
        self.counters.wall_s = self._wall()
        self._mark = self.counters.charge(self.schedule, self.counters.wall_s, self._mark)
        later = self.schedule[self.counters.phase :]
        practice_later = any(isinstance(p, Practice) for p in later)
        practice_net_later = practice_later or any(
            isinstance(p, Transfer) and p.source == "practice" for p in later
        )
        return checkpoints.RunState(
            run_id=self.run_dir.name,
            config_hash=self.spec.config_hash,
            counters=self.counters.copy(),
            arithmetic=self.arithmetic,
            records=self.records.state(),
            learner=self.learner.state_dict(practice_net_later, practice_later),
            env_rng=dict(self.env.unwrapped.np_random.bit_generator.state),
            env_seeded=self._env_seeded,
            env_state=env_state(self.env) if self._env_seeded else None,
            episode=None
            if self._obs is None
            else checkpoints.Episode(self._obs.copy(), self._ep_return, self._ep_length),
        )

    def load_state(self, state: checkpoints.RunState) -> None:
        self.counters = state.counters
        self.arithmetic = state.arithmetic
        self.records.load_state(state.records)
        self.learner.load_state_dict(state.learner)
        self.env.unwrapped.np_random.bit_generator.state = state.env_rng
        self._env_seeded = state.env_seeded
        if state.env_state is not None:
            try:
                restore_env_state(self.env, state.env_state)
            except ValueError as exc:
                raise checkpoints.OldCheckpoint(
                    f"run {self.run_dir.name}: its checkpoint cannot be resumed: {exc}; "
                    "remove it and the rerun starts over"
                ) from exc
        if state.episode is not None:
            self._obs = np.asarray(state.episode.obs).copy()
            self._ep_return, self._ep_length = state.episode.return_, state.episode.length
        self._wall_at_start = self._mark = self.counters.wall_s

    def position(self) -> tuple[int, ...]:
        c = self.counters
        return (c.phase, c.phase_progress, c.env_interactions, c.practice_updates, c.episode)

    def where(self) -> str:
        """The position in the schedule, in words (for messages and ``status``)."""
        return describe_position(self.schedule, self.counters.phase, self.counters.phase_progress)

    def check_finite(self) -> None:
        """Never checkpoint a diverged run: the last good checkpoint stays the last one."""
        bad_loss, label = self.records.non_finite_loss(), self.learner.non_finite_network()
        if bad_loss is not None:
            what = f"the {bad_loss[0]} loss became {bad_loss[1]} before"
        elif label is not None:
            what = f"the {label} network's weights are not finite at"
        else:
            return
        raise Diverged(f"run {self.run_dir.name}: {what} {self.where()}")

    def saved(self, status: str, error: str | None = None) -> None:
        """After a checkpoint: the rows (from the checkpointed list) and the manifest."""
        if status == "running":
            self.files.write_rows(self.records.rows, self.records.step_rows)
        self._record_status(status, error)

    def _finish(self) -> None:
        self.counters.wall_s = self._wall()
        if self.records.scalars is not None:
            self.records.scalars.flush()
        self.files.write_rows(self.records.rows, self.records.step_rows)
        done = self.manifest("done")
        done.files = integrity.file_hashes(self.files)  # what `practice verify` checks
        done.rates = measured_rates(done) or None  # what the estimates learn from
        self.files.record(done)
        checkpoints.remove(self.files)
