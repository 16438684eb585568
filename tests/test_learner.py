"""The agent of a run (practicecli/agent/learner.py): the steps that change its networks and
what its state carries, on the real maze environment and networks."""

from __future__ import annotations

import numpy as np
import torch

from practicecli.agent.learner import Learner
from practicecli.agent.networks import layer_parameters
from practicecli.envs import registry
from practicecli.specs.profiles import resolve

CPU = torch.device("cpu")
CONV = ("conv1", "conv2", "conv3")


def learner(method: str = "one-step", reading: str = "careful", seed: int = 0) -> Learner:
    spec = resolve("maze8", method, "smoke", None, reading)
    env = registry.make_env(spec)
    torch.manual_seed(seed)
    shape = env.observation_space.shape
    assert shape is not None
    return Learner(spec, seed, tuple(shape), False, int(env.action_space.n), CPU,
                   practice_network=method != "base", practice_memory=method != "base")  # fmt: skip


def test_transfer_copies_exactly_the_named_layers_and_resyncs_the_target():
    lr = learner()  # careful: target synced by episodes, so the target is a copy
    assert lr.has_target_copy and lr.practice_net is not None
    fc_before = lr.q_net.torso.fc.weight.detach().clone()
    lr.transfer("practice", "q", CONV)
    for layer in CONV:
        for name, p in layer_parameters(lr.q_net, layer).items():
            assert torch.equal(p, layer_parameters(lr.practice_net, layer)[name])
            assert torch.equal(layer_parameters(lr.target_net, layer)[name], p)
    assert torch.equal(lr.q_net.torso.fc.weight, fc_before)  # fc was not named: untouched


def test_the_literal_target_is_the_online_network_itself():
    lit = learner("base", "literal")  # Table 5.1 read literally: synced every env step
    assert not lit.has_target_copy and lit.target_net is lit.q_net


def test_freezing_is_per_network_and_survives_a_state_round_trip():
    lr = learner()
    lr.freeze(("conv1",), ("q",))
    lr.freeze(("conv1", "conv2"), ("q",))
    assert lr.frozen == ("conv1", "conv2") and lr.frozen_networks == ("q",)
    assert not layer_parameters(lr.q_net, "conv2")["weight"].requires_grad
    assert layer_parameters(lr.practice_net, "conv2")["weight"].requires_grad  # not named
    other = learner(seed=1)
    other.load_state_dict(lr.state_dict(keep_practice_net=True, keep_practice_memory=True))
    assert other.frozen == ("conv1", "conv2")
    assert not layer_parameters(other.q_net, "conv1")["weight"].requires_grad
    assert torch.equal(other.q_net.torso.conv3.weight, lr.q_net.torso.conv3.weight)


def test_epsilon_one_draws_the_random_action_from_the_acting_rng():
    lr = learner()
    # the acting RNG is the first of the seed's three streams: one uniform, then the action
    rng = np.random.default_rng(np.random.SeedSequence(0).spawn(3)[0])
    obs = np.zeros(lr.obs_shape, dtype=np.uint8)
    for _ in range(20):
        assert rng.random() < 1.0
        assert lr.act(obs, 1.0) == int(rng.integers(lr.num_actions))
    q = lr.q_net(lr.tensors.to_input(obs[None]))
    assert lr.act(obs, 0.0) == int(q.argmax(1))


def test_a_practice_step_moves_the_practice_network_only():
    lr = learner()
    mem = lr.practice_memory
    assert mem is not None and lr.practice_net is not None
    rng = np.random.default_rng(3)
    for _ in range(64):
        obs = rng.integers(0, 256, lr.obs_shape, dtype=np.uint8)
        nxt = rng.integers(0, 256, lr.obs_shape, dtype=np.uint8)
        mem.add(obs, int(rng.integers(4)), 0.0, nxt, False, False, False)
    q_before = [p.detach().clone() for p in lr.q_net.parameters()]
    p_before = [p.detach().clone() for p in lr.practice_net.parameters()]
    loss = lr.practice_step(mem)
    assert float(loss.detach()) > 0
    assert all(torch.equal(a, b) for a, b in zip(q_before, lr.q_net.parameters(), strict=True))
    moved = [
        not torch.equal(a, b) for a, b in zip(p_before, lr.practice_net.parameters(), strict=True)
    ]
    assert any(moved)


def test_the_state_leaves_out_what_the_schedule_no_longer_needs():
    lr = learner()
    full = lr.state_dict(keep_practice_net=True, keep_practice_memory=True)
    lean = lr.state_dict(keep_practice_net=False, keep_practice_memory=False)
    assert {"practice_net", "practice_opt", "practice_memory"} <= set(full)
    assert not {"practice_net", "practice_opt", "practice_memory"} & set(lean)
    assert {"q_net", "rl_opt", "replay", "rng", "target_net"} <= set(lean)
