"""Every fast path of the engine gives the numbers of the plain path it replaces.

The plain DQN update is the bare loop of `practice bench update` (an ``nn.Sequential``
Nature-DQN, NCHW tensors, written CleanRL style); the engine adds channels-last
tensors, a target network that is the online one when Table 5.1 syncs every step,
inference mode when acting and bf16 autocast on request. Tolerances: fp32 paths agree
to 1e-5 (only the order of float operations differs); bf16 keeps 8 bits of mantissa,
so its Q-values and loss agree to 5e-2 relative.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from practicecli.agent.networks import set_frozen
from practicecli.agent.replay import Batch
from practicecli.bench.update import _BareUpdate
from practicecli.errors import RunFailure
from practicecli.run.engine import Engine, NullReporter
from practicecli.specs.profiles import resolve

CPU = torch.device("cpu")
NOWHERE = Path("/nonexistent-unused")  # the engines below never write


def _engine(env: str, **overrides: str) -> Engine:
    spec = resolve(env, "base", "paper", {"dqn.replay_capacity": "1000", **overrides})
    return Engine(spec, 0, NOWHERE, CPU)


def _batches(eng: Engine, n: int, seed: int = 0) -> list[Batch]:
    rng = np.random.default_rng(seed)
    bs, shape = eng.spec.dqn.batch_size, eng.learner.obs_shape
    return [
        Batch(
            obs=rng.integers(0, 256, (bs, *shape), dtype=np.uint8),
            actions=rng.integers(0, eng.learner.num_actions, bs).astype(np.int64),
            rewards=rng.choice(np.array([-1.0, 0.0, 1.0], dtype=np.float32), bs),
            next_obs=rng.integers(0, 256, (bs, *shape), dtype=np.uint8),
            terminated=rng.random(bs) < 0.2,
        )
        for _ in range(n)
    ]


def _bare_like(eng: Engine, channels_last: bool) -> _BareUpdate:
    bare = _BareUpdate(
        eng.spec,
        eng.learner.obs_shape,
        eng.learner.channels_first,
        eng.learner.num_actions,
        CPU,
        channels_last,
    )
    with torch.no_grad():  # same weights, matched by order (conv1..fc, then the head)
        for p_bare, p_eng in zip(
            bare.online.parameters(), eng.learner.q_net.parameters(), strict=True
        ):
            p_bare.copy_(p_eng)
        if bare.target is not bare.online:
            bare.target.load_state_dict(bare.online.state_dict())
    return bare


@pytest.mark.parametrize("env", ["maze8", "breakout"])
def test_engine_update_equals_the_bare_nchw_loop(env):
    """maze8: target = online (synced every step); breakout: a separate target network
    (Table 5.2), minibatch 64, RMSprop. One update: same loss, same gradients, same
    weights after the step. RMSprop's first step moves every weight by lr/sqrt(1 - alpha)
    times the sign of its gradient, so a weight whose gradient is float noise may move
    either way: weights whose gradients agree in sign must agree to 1e-6 after the step,
    the others by at most two steps."""
    eng = _engine(env)
    bare = _bare_like(eng, channels_last=False)
    b = _batches(eng, 1)[0]
    loss = float(eng.dqn_update(b))
    bare_loss = _bare_loss(bare, b)
    assert loss == pytest.approx(bare_loss, rel=1e-5, abs=1e-7)
    pairs = list(zip(bare.online.parameters(), eng.learner.q_net.parameters(), strict=True))
    step = eng.spec.dqn.lr / (1 - eng.spec.dqn.rmsprop_alpha) ** 0.5  # RMSprop's first step
    for p_bare, p_eng in pairs:
        # Compared as vectors. Summation order differs (channels-last), and a ReLU whose
        # input is within float error of 0 may pass its gradient in one implementation
        # and not the other: on Breakout's conv1/conv2 that is about 5e-4 of the norm.
        assert _rel(p_eng.grad, p_bare.grad) < 2e-3
        diff = (p_bare - p_eng).detach().abs()
        # where |g| >> eps/sqrt(1 - alpha), the step is lr/sqrt(1 - alpha) times sign(g)
        clear = (p_bare.grad * p_eng.grad > 0) & (p_eng.grad.abs() > 1e-5)
        assert int(clear.sum()) > 0
        assert float(diff[clear].max()) <= 1e-6
        assert float(diff.max()) <= 2 * step + 1e-6  # a flipped sign: one step each way
    assert eng.learner.q_net.torso.conv1.weight.is_contiguous(memory_format=torch.channels_last)


def _rel(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).norm() / b.norm())


def _bare_loss(bare: _BareUpdate, b: Batch) -> float:
    """Run one bare update and return its loss (recomputed before the step)."""
    from torch.nn import functional as F

    with torch.no_grad():
        obs, nxt = bare._x(b.obs), bare._x(b.next_obs)
        next_q = bare.target(nxt).max(dim=1).values
        done = torch.from_numpy(b.terminated).float()
        y = torch.from_numpy(b.rewards) + bare.d.gamma * (1.0 - done) * next_q
        q = bare.online(obs).gather(1, torch.from_numpy(b.actions)[:, None]).squeeze(1)
        loss = float(F.huber_loss(q, y, delta=bare.d.huber_delta))
    bare(b)
    return loss


def test_channels_last_gives_the_nchw_q_values_and_gradients():
    eng = _engine("breakout")
    bare = _bare_like(eng, channels_last=False)
    b = _batches(eng, 1)[0]
    q_eng = eng.learner.q_net(eng.learner.tensors.to_input(b.obs))
    q_bare = bare.online(bare._x(b.obs))
    assert torch.allclose(q_eng, q_bare, rtol=1e-5, atol=1e-6)
    q_eng.sum().backward()
    q_bare.sum().backward()
    for p_bare, p_eng in zip(bare.online.parameters(), eng.learner.q_net.parameters(), strict=True):
        assert _rel(p_eng.grad, p_bare.grad) < 1e-4


def test_acting_in_inference_mode_picks_the_greedy_action_of_a_plain_forward():
    eng = _engine("maze8")
    obs = _batches(eng, 1)[0].obs
    for o in obs[:10]:
        with torch.no_grad():
            expected = int(eng.learner.q_net(eng.learner.tensors.to_input(o[None])).argmax(1))
        assert eng.learner.act(o, eps=0.0) == expected
    assert eng.learner.q_net.torso.conv1.weight.grad is None  # acting left no gradient behind


def test_bf16_update_tracks_fp32_within_tolerance():
    e32 = _engine("breakout")
    e16 = _engine("breakout", precision="bf16")
    e16.learner.q_net.load_state_dict(e32.learner.q_net.state_dict())
    e16.learner.target_net.load_state_dict(e32.learner.target_net.state_dict())
    b = _batches(e32, 1, seed=3)[0]
    q32 = e32.learner.q_net(e32.learner.tensors.to_input(b.obs))
    with e16.learner.tensors.autocast():
        q16 = e16.learner.q_net(e16.learner.tensors.to_input(b.obs)).float()
    assert torch.allclose(q16, q32, rtol=5e-2, atol=5e-3)
    l32, l16 = float(e32.dqn_update(b)), float(e16.dqn_update(b))
    assert l16 == pytest.approx(l32, rel=5e-2)
    # the weights stay fp32 under autocast: only the matmuls ran in bf16
    assert all(p.dtype == torch.float32 for p in e16.learner.q_net.parameters())


def test_compiled_update_equals_the_eager_one_and_honours_a_freeze():
    """compile=on: the same losses and weights as eager, to float tolerance (inductor
    fuses the pixel scaling, ReLUs, loss and RMSprop, so only the order of float
    operations differs); freezing the convolutions recompiles, and they stay put."""
    eager, comp = _engine("maze8", compile="off"), _engine("maze8", compile="on")
    comp.learner.q_net.load_state_dict(eager.learner.q_net.state_dict())
    init = [p.detach().clone() for p in eager.learner.q_net.parameters()]
    for i, b in enumerate(_batches(eager, 3, seed=5)):
        if i == 2:  # a Freeze phase between spells of RL
            for e in (eager, comp):
                set_frozen(e.learner.q_net, ("conv1", "conv2", "conv3"))
            frozen = comp.learner.q_net.torso.conv2.weight.detach().clone()
        l_eager, l_comp = float(eager.dqn_update(b)), float(comp.dqn_update(b))
        assert l_comp == pytest.approx(l_eager, rel=1e-5, abs=1e-7)
    assert torch.equal(comp.learner.q_net.torso.conv2.weight, frozen)
    pairs = zip(
        eager.learner.q_net.parameters(), comp.learner.q_net.parameters(), init, strict=True
    )
    for p_e, p_c, p0 in pairs:  # what the three updates moved, layer by layer
        moved_e, moved_c = (p_e - p0).detach(), (p_c - p0).detach()
        assert float(moved_e.norm()) > 0
        assert _rel(moved_c, moved_e) < 1e-4  # measured: at most 8e-6 (fc)
    assert comp.counters.rl_updates == eager.counters.rl_updates == 3


def test_compile_auto_means_long_rl_runs_only():
    assert _engine("breakout").compile_wanted()  # Table 5.2: 5,000,000 RL steps
    assert not _engine("maze8").compile_wanted()  # 300 episodes: compiling would not pay
    smoke = resolve("breakout", "base", "smoke", {})
    assert not Engine(smoke, 0, NOWHERE, CPU).compile_wanted()  # 400 steps
    assert _engine("maze8", compile="on").compile_wanted()
    assert not _engine("breakout", compile="off").compile_wanted()


def test_without_a_cxx_compiler_auto_runs_eagerly_and_on_fails():
    """A real inductor failure (no C++ compiler): compile=auto notes it and gives the
    eager update's loss; compile=on fails the run with the reason in one line."""
    import torch._inductor.config as inductor_config

    no_cxx = {"fx_graph_cache": False, "cpp.cxx": ("/nonexistent-cxx",)}
    with inductor_config.patch(no_cxx):
        _no_cxx_compiler_checks()


def _no_cxx_compiler_checks() -> None:
    notes: list[str] = []

    class Notes(NullReporter):
        def note(self, message: str) -> None:
            notes.append(message)

    eager = _engine("breakout", compile="off")
    spec = resolve("breakout", "base", "paper", {"dqn.replay_capacity": "1000"})
    auto = Engine(spec, 0, NOWHERE, CPU, Notes())  # auto: 5,000,000 RL steps, compiled
    b = _batches(eager, 1)[0]
    assert float(auto.dqn_update(b)) == pytest.approx(float(eager.dqn_update(b)), rel=1e-6)
    assert len(notes) == 1 and "No working C++ compiler" in notes[0]
    assert (
        auto.learner.update is not None and auto.learner.update.fns == auto.learner.update.eager()
    )  # eager from now on
    for p_auto, p_eager in zip(
        auto.learner.q_net.parameters(), eager.learner.q_net.parameters(), strict=True
    ):
        assert torch.equal(p_auto, p_eager)  # the same eager step, applied once
    on = _engine("maze8", compile="on")
    b = _batches(on, 1)[0]
    with pytest.raises(RunFailure, match=r"^compile=on: torch.compile failed \(InductorError"):
        on.dqn_update(b)
    assert on.counters.rl_updates == 0
