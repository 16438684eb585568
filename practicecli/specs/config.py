"""Typed, frozen experiment specs: every hyperparameter of Tables 5.1 and 5.2.

A ``RunSpec`` is one (environment, method, configuration); with a seed it is a run.
Its content hash (``config_hash``) is the run's identity: change any field that can
change a result and the run is a new one. Every field can be overridden from the
command line as ``--set section.field=value`` (``practice show`` prints the keys).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import typing
from dataclasses import dataclass, field
from typing import Any, Literal, get_origin

from practicecli.errors import UsageError

METHODS = ("base", "one-step", "iterative", "shared")
MAZE_ENVS = ("maze8", "maze16")
ATARI_ENVS = ("pong", "breakout", "freeway")
ENVS = MAZE_ENVS + ATARI_ENVS
PROFILES = ("paper", "quick", "smoke")
PRECISIONS = ("fp32", "bf16")
COMPILE_MODES = ("auto", "on", "off")
LAYERS = ("conv1", "conv2", "conv3", "fc")
CONV = ("conv1", "conv2", "conv3")
DENSE = ("fc",)


@dataclass(frozen=True)
class EnvConfig:
    """Which environment, and which layout for the maze."""

    id: str = "maze8"
    """Environment: maze8, maze16 (Visual Maze), pong, breakout, freeway (Atari)."""
    map_file: str | None = None
    """Maze only: a text map to use instead of the shipped default layout."""
    layout_seed: int | None = None
    """Maze only: draw a random solvable layout with this seed instead of the default."""
    max_episode_steps: int = 500  # env steps (agent steps on Atari)
    """Episodes are truncated after this many moves (maze: 500 in the thesis; Atari:
    27,000 agent steps = 108,000 frames, ALE's default)."""

    @property
    def is_maze(self) -> bool:
        """The Visual Maze, not an Atari game (``envs.registry`` checks at import that
        its kinds agree with these lists)."""
        return self.id in MAZE_ENVS


@dataclass(frozen=True)
class EpsilonConfig:
    """The ε-greedy exploration schedule of the RL phases."""

    kind: Literal["exponential", "linear"] = "exponential"
    """exponential: ε = start * decay**episode (Table 5.1); linear: start → end over decay_steps."""
    start: float = 1.0
    """ε at the first RL episode or step."""
    end: float = 0.0
    """Lower bound of ε (linear: its final value)."""
    decay: float = 0.99  # per RL episode
    """exponential only: factor applied per RL episode."""
    decay_steps: int = 1_000_000  # RL env steps
    """linear only: RL env steps from start to end."""
    clock: Literal["episode", "step"] = "episode"
    """exponential only: what the exponent counts. episode: ε = start * decay**(RL
    episodes), Table 5.1 read literally; step: ε = start * decay**(RL env steps), the
    Keras-tutorial pattern ε <- decay * ε after every step (floored at ``end``)."""


@dataclass(frozen=True)
class DQNConfig:
    """The RL training phases: DQN with Huber loss, RMSprop and a target network."""

    batch_size: int = 50  # transitions
    """Minibatch size of each DQN update."""
    replay_capacity: int = 1_000  # transitions
    """RL replay memory size."""
    gamma: float = 0.9
    """Discount factor."""
    lr: float = 1e-3
    """RMSprop learning rate."""
    rmsprop_alpha: float = 0.99
    """RMSprop smoothing constant (PyTorch's default; the thesis is silent)."""
    rmsprop_eps: float = 1e-8
    """RMSprop epsilon (PyTorch's default; the thesis is silent)."""
    rmsprop_centered: bool = False
    """Centred RMSprop (normalise by the gradient's variance, not its second moment)."""
    huber_delta: float = 1.0
    """δ of the Huber loss (Eq. 4.1)."""
    target_update_env_steps: int = 1  # env steps
    """target_update_unit env_steps: copy the online network into the target network every
    this many RL env steps (1: the target is the online network before each update)."""
    target_update_unit: Literal["env_steps", "episodes"] = "env_steps"
    """What the target-sync period counts: RL env steps (target_update_env_steps) or RL
    episodes (target_update_episodes, synced at the end of an episode)."""
    target_update_episodes: int = 1  # RL episodes
    """target_update_unit episodes: copy the online network into the target network at the
    end of every this many RL episodes."""
    learning_starts: int = 50  # env steps
    """No update before the replay holds this many transitions."""
    train_every: int = 1  # env steps
    """One DQN update every this many env steps."""
    epsilon: EpsilonConfig = field(default_factory=EpsilonConfig)
    """Exploration schedule."""


@dataclass(frozen=True)
class PracticeConfig:
    """The practice phases: predict Δs = s' - s for every action, MSE on the taken slice."""

    batch_size: int = 50  # transitions
    """Minibatch size of each practice update."""
    lr: float = 1e-4
    """Adam learning rate."""
    memory_size: int = 10_000  # transitions
    """n_pr: random-action transitions collected for the practice memory."""
    initial_steps: int = 10_000  # gradient steps
    """d_pr(0): gradient steps of the initial practice."""
    iteration_steps: int = 1_000  # gradient steps
    """d_pr(k), k >= 1: gradient steps of each short practice."""
    target: Literal["stack", "last_frame"] = "stack"
    """Δs over the whole observation (stack) or only its newest frame (Atari)."""
    head: Literal["taken", "full"] = "taken"
    """Compute only the taken action's slice of the head, or every action's (equal loss)."""


@dataclass(frozen=True)
class ScheduleConfig:
    """Budgets and layer transfers of the phase schedules (Chapter 4)."""

    rl_budget: int = 300  # RL episodes or RL env steps, see budget_unit
    """d_tr(0): RL training budget, the same for every method of a figure."""
    budget_unit: Literal["episodes", "env_steps"] = "episodes"
    """Unit of rl_budget, iteration_rl and shared_initial_rl."""
    n_iter: int = 20
    """N_iter: cap on the short RL/practice iterations (iterative, shared)."""
    iteration_rl: int = 20  # budget_unit
    """d_tr(k): RL training per iteration."""
    shared_initial_rl: int = 20  # budget_unit
    """d_itr(0): RL training before the delayed practice of `shared`."""
    shared_initial_practice: int = 2_500  # gradient steps
    """d_pr(0) of `shared`: gradient steps of the delayed practice."""
    initial_transfer: tuple[str, ...] = CONV
    """Layers copied after the initial practice (Θ_pr(0))."""
    iteration_transfer: tuple[str, ...] = DENSE
    """Layers moved between the networks in each iteration (Eq. 4.2, 4.3)."""
    iteration_frozen: tuple[str, ...] = CONV
    """Layers locked in iterative and shared (from freeze_start on)."""
    freeze_start: Literal["initial_transfer", "first_short_practice"] = "initial_transfer"
    """When iteration_frozen is locked: right after the initial transfer (the first RL
    spell trains only the unfrozen layers), or from the first short practice on (the
    first RL spell still fine-tunes them)."""
    freeze_networks: Literal["both", "q", "practice"] = "both"
    """Which network's layers are locked: both, only the Q (training) network, or only
    the practice network."""
    lock_after_transfer: bool = False
    """one-step only: lock iteration_frozen right after the initial transfer, as
    iterative does, with no short practices (the variant ``one-step-locked``)."""
    early_stop: Literal["off", "plateau"] = "off"
    """Stop RL training at convergence: off (equal budgets on the x-axis), or plateau."""
    early_stop_patience: int = 250_000  # env steps
    """plateau: stop when the mean return of the last 100 episodes has not beaten its
    best by early_stop_min_delta for this many RL env steps."""
    early_stop_min_delta: float = 0.5  # return
    """plateau: the least rise of the 100-episode mean that counts as progress."""


@dataclass(frozen=True)
class EvalConfig:
    """Evaluation episodes that nothing learns from (rows of kind ``eval``): greedy ones
    during training (off by default) and a final evaluation after the last phase (Atari:
    the Nature DQN protocol, Mnih et al. 2015, Methods: 30 games, ε = 0.05, at most
    5 minutes, 18,000 frames, each, from 1-30 no-op starts)."""

    every_episodes: int = 0  # RL episodes
    """Evaluate greedily after every this many RL episodes; 0 turns it off."""
    episodes: int = 1  # episodes
    """Greedy episodes per evaluation (the maze is deterministic: one is enough there)."""
    final_episodes: int = 0  # episodes (whole games on Atari)
    """Episodes of the final evaluation after the last phase; 0 turns it off."""
    final_epsilon: float = 0.0  # probability
    """ε of the final evaluation's ε-greedy policy (its own RNG, seeded per episode)."""
    final_max_steps: int = 0  # agent steps
    """Cap on one final-evaluation episode (truncated there); 0: the environment's own."""


@dataclass(frozen=True)
class RunSpec:
    """One environment and method with all its hyperparameters."""

    env: EnvConfig
    """The environment."""
    method: str
    """base, one-step, iterative or shared."""
    dqn: DQNConfig = field(default_factory=DQNConfig)
    """RL training."""
    practice: PracticeConfig = field(default_factory=PracticeConfig)
    """Practice."""
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    """Budgets and transfers."""
    eval: EvalConfig = field(default_factory=EvalConfig)
    """Greedy evaluation episodes (rows of kind eval), off by default."""
    precision: Literal["fp32", "bf16"] = "fp32"
    """Arithmetic of the forward and backward passes (bf16: autocast)."""
    profile: str = "paper"
    """Which profile the spec was resolved from (a label, not part of the hash)."""
    variant: str = ""
    """The named variant of ``method`` this spec is (``variants.py``), or "" for the
    method itself; a label: the variant's own values are in the hash."""
    reading: str = "literal"
    """Which reading of the thesis's open settings the spec was resolved under
    (`practice readings`), or custom; a label, not part of the hash."""
    checkpoint_interval_s: float = 600.0  # seconds of wall time
    """Checkpoint at least this often, at any step; not part of the hash."""
    checkpoint_phase_ends: Literal["all", "costly", "none"] = "all"
    """Which phase ends checkpoint: every collection, practice and RL phase (all), only
    collection and the first practice (costly), none (smoke: runs last seconds). Not
    part of the hash."""
    compile: Literal["auto", "on", "off"] = "auto"
    """torch.compile the DQN update (the TD loss with its forward and backward, and the
    RMSprop step): on, off, or auto (on for runs of at least 100,000 RL env steps, where
    the one-off compile of about half a minute pays). Same results to float tolerance;
    not part of the hash."""
    log_interval: int = 100  # env steps or gradient steps
    """Step-level logs (losses, ε) are averaged over this many steps."""

    @functools.cached_property
    def config_hash(self) -> str:
        """The content hash, computed once per spec (a frozen spec cannot change; a
        ``dataclasses.replace`` is a new spec with its own)."""
        return config_hash(self)

    @property
    def arm(self) -> str:
        """What this run is compared as: the variant's name, else the method."""
        return self.variant or self.method


# Fields that cannot change a result (beyond float tolerance): left out of the hash.
HASH_EXCLUDED = {
    "profile",
    "reading",
    "variant",
    "checkpoint_interval_s",
    "checkpoint_phase_ends",
    "compile",
}
# Fields added after runs existed: left out of the hash while at these values (today's
# behaviour), so a run made before the field existed keeps its identity.
HASH_OPTIONAL = {
    "dqn.epsilon.clock": "episode",
    "dqn.rmsprop_centered": False,
    "dqn.target_update_unit": "env_steps",
    "dqn.target_update_episodes": 1,
    "schedule.freeze_start": "initial_transfer",
    "schedule.freeze_networks": "both",
    "schedule.lock_after_transfer": False,
    "eval.every_episodes": 0,
    "eval.episodes": 1,
    "eval.final_episodes": 0,
    "eval.final_epsilon": 0.0,
    "eval.final_max_steps": 0,
}
# Fields fixed by the figure: `--set` may not change them.
IDENTITY_KEYS = {"env.id", "method"}


def to_dict(spec: Any) -> dict[str, Any]:
    return dataclasses.asdict(spec)


def config_hash(spec: RunSpec) -> str:
    """sha256 over the canonical JSON of every field that can change a result."""
    d = to_dict(spec)
    for key in HASH_EXCLUDED:
        d.pop(key, None)
    for key, default in HASH_OPTIONAL.items():
        *parents, leaf = key.split(".")
        node = d
        for p in parents:
            node = node[p]
        if node[leaf] == default and type(node[leaf]) is type(default):
            del node[leaf]
    if not d["eval"]:
        del d["eval"]
    blob = json.dumps(d, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


@functools.cache
def field_types(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints(cls)``, resolved once per class (do not mutate the dict):
    resolving the string annotations was nine tenths of reading a manifest."""
    return typing.get_type_hints(cls)


def from_dict(d: dict[str, Any]) -> RunSpec:
    """Rebuild a spec from ``to_dict`` output (a manifest)."""

    def build(cls: Any, values: dict[str, Any]) -> Any:
        hints = field_types(cls)
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name not in values:
                continue
            v = values[f.name]
            t = hints[f.name]
            if dataclasses.is_dataclass(t):
                v = build(t, v)
            elif get_origin(t) is tuple:
                v = tuple(v)
            kwargs[f.name] = v
        return cls(**kwargs)

    return typing.cast(RunSpec, build(RunSpec, d))


def flatten(spec: Any, prefix: str = "") -> dict[str, Any]:
    """``{"dqn.lr": 0.001, ...}``: every leaf field under the key that ``--set`` takes."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(spec):
        v = getattr(spec, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def format_value(v: Any) -> str:
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return ",".join(str(x) for x in v)
    return str(v)


def validate(spec: RunSpec) -> None:
    """Range checks: name the key, the bad value and what is allowed."""

    def need(ok: bool, key: str, what: str) -> None:
        if not ok:
            value = format_value(flatten(spec)[key])
            raise UsageError(f"{key}={value} is out of range: {what}")

    if spec.env.id not in ENVS:
        raise UsageError(f"unknown environment {spec.env.id!r} (valid: {', '.join(ENVS)})")
    if spec.method not in METHODS:
        raise UsageError(f"unknown method {spec.method!r} (valid: {', '.join(METHODS)})")
    d, p, s = spec.dqn, spec.practice, spec.schedule
    for key, val in (("dqn.lr", d.lr), ("practice.lr", p.lr)):
        need(val > 0, key, "the learning rate must be > 0")
    need(0 <= d.gamma <= 1, "dqn.gamma", "the discount must be in [0, 1]")
    need(d.huber_delta > 0, "dqn.huber_delta", "must be > 0")
    need(d.replay_capacity >= 1, "dqn.replay_capacity", "must be >= 1")
    need(d.batch_size >= 1, "dqn.batch_size", "must be >= 1")
    need(
        d.batch_size <= d.replay_capacity,
        "dqn.batch_size",
        f"the batch must not exceed dqn.replay_capacity={d.replay_capacity}",
    )
    need(d.rmsprop_alpha > 0 and d.rmsprop_alpha < 1, "dqn.rmsprop_alpha", "must be in (0, 1)")
    need(d.rmsprop_eps > 0, "dqn.rmsprop_eps", "must be > 0")
    need(d.target_update_env_steps >= 1, "dqn.target_update_env_steps", "must be >= 1")
    need(d.target_update_episodes >= 1, "dqn.target_update_episodes", "must be >= 1")
    need(d.train_every >= 1, "dqn.train_every", "must be >= 1")
    need(d.learning_starts >= d.batch_size, "dqn.learning_starts", "must be >= dqn.batch_size")
    e = d.epsilon
    need(0 <= e.start <= 1, "dqn.epsilon.start", "must be in [0, 1]")
    need(0 <= e.end <= e.start, "dqn.epsilon.end", "must be in [0, dqn.epsilon.start]")
    need(0 < e.decay <= 1, "dqn.epsilon.decay", "must be in (0, 1]")
    need(e.decay_steps >= 1, "dqn.epsilon.decay_steps", "must be >= 1")
    need(
        e.clock == "episode" or e.kind == "exponential",
        "dqn.epsilon.clock",
        "the clock is for the exponential schedule (linear counts RL env steps)",
    )
    need(spec.eval.every_episodes >= 0, "eval.every_episodes", "must be >= 0 (0: off)")
    need(spec.eval.episodes >= 1, "eval.episodes", "must be >= 1")
    need(spec.eval.final_episodes >= 0, "eval.final_episodes", "must be >= 0 (0: off)")
    need(0.0 <= spec.eval.final_epsilon <= 1.0, "eval.final_epsilon", "must be in [0, 1]")
    need(spec.eval.final_max_steps >= 0, "eval.final_max_steps", "must be >= 0 (0: none)")
    need(p.batch_size >= 1, "practice.batch_size", "must be >= 1")
    need(p.memory_size >= 1, "practice.memory_size", "must be >= 1")
    if s.lock_after_transfer and spec.method != "one-step":
        raise UsageError(
            f"schedule.lock_after_transfer is for one-step (iterative and shared lock by "
            f"schedule.freeze_start), not {spec.method}"
        )
    if spec.method in ("one-step", "iterative"):
        need(
            p.batch_size <= p.memory_size,
            "practice.batch_size",
            f"the batch must not exceed practice.memory_size={p.memory_size}",
        )
    if spec.method == "shared":
        need(
            p.batch_size <= d.replay_capacity,
            "practice.batch_size",
            f"shared practice draws from the replay (dqn.replay_capacity={d.replay_capacity})",
        )
    need(p.initial_steps >= 0, "practice.initial_steps", "must be >= 0")
    need(p.iteration_steps >= 0, "practice.iteration_steps", "must be >= 0")
    need(s.rl_budget >= 1, "schedule.rl_budget", "must be >= 1")
    need(s.n_iter >= 0, "schedule.n_iter", "must be >= 0")
    need(s.iteration_rl >= 1, "schedule.iteration_rl", "must be >= 1")
    need(s.shared_initial_rl >= 1, "schedule.shared_initial_rl", "must be >= 1")
    need(s.shared_initial_practice >= 0, "schedule.shared_initial_practice", "must be >= 0")
    need(spec.env.max_episode_steps >= 1, "env.max_episode_steps", "must be >= 1")
    need(spec.checkpoint_interval_s > 0, "checkpoint_interval_s", "must be > 0")
    need(spec.log_interval >= 1, "log_interval", "must be >= 1")
    need(s.early_stop_patience >= 1, "schedule.early_stop_patience", "must be >= 1")
    atari = not spec.env.is_maze
    need(
        atari or p.target == "stack",
        "practice.target",
        "last_frame is for Atari's frame stacks (valid on the maze: stack)",
    )
    if atari and (spec.env.map_file is not None or spec.env.layout_seed is not None):
        raise UsageError("env.map_file and env.layout_seed are for the maze, not Atari")
    if spec.env.map_file is not None and spec.env.layout_seed is not None:
        raise UsageError("env.map_file and env.layout_seed: give one or the other, not both")
