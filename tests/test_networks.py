from __future__ import annotations

import torch

from practicecli.agent.networks import (
    PracticeNetwork,
    QNetwork,
    conv_output_hw,
    set_frozen,
    transfer_layers,
)


def test_shapes_and_conv_sizes():
    assert conv_output_hw(80, 80) == (6, 6)
    assert conv_output_hw(160, 160) == (16, 16)
    assert conv_output_hw(84, 84) == (7, 7)
    q = QNetwork(3, 80, 80, 4)
    assert q(torch.rand(2, 3, 80, 80)).shape == (2, 4)
    p = PracticeNetwork(3, 80, 80, 4, (3, 80, 80))
    assert p(torch.rand(2, 3, 80, 80)).shape == (2, 4, 3, 80, 80)
    # the literal head: Linear(512, 4 * 19200)
    assert p.practice_head.weight.numel() + p.practice_head.bias.numel() == 512 * 76800 + 76800


def test_taken_action_slice_equals_full_head_loss_and_gradients():
    torch.manual_seed(0)
    full = PracticeNetwork(3, 80, 80, 4, (3, 80, 80))
    sliced = PracticeNetwork(3, 80, 80, 4, (3, 80, 80))
    sliced.load_state_dict(full.state_dict())
    x = torch.rand(7, 3, 80, 80)
    a = torch.tensor([0, 3, 3, 1, 0, 3, 1])  # action 2 absent: its block gets zero gradient
    target = torch.rand(7, 3, 80, 80) * 2 - 1
    loss_full = ((full(x)[torch.arange(7), a] - target) ** 2).mean()
    loss_sliced = ((sliced.predict_taken(x, a) - target) ** 2).mean()
    loss_full.backward()
    loss_sliced.backward()
    assert torch.allclose(loss_full, loss_sliced, rtol=1e-6, atol=1e-7)
    for (name, p1), (_, p2) in zip(full.named_parameters(), sliced.named_parameters(), strict=True):
        assert torch.allclose(p1.grad, p2.grad, rtol=1e-4, atol=1e-7), name
    assert torch.count_nonzero(sliced.practice_head.weight.grad[2]) == 0


def _full_and_sliced():
    torch.manual_seed(0)
    full = PracticeNetwork(3, 36, 36, 4, (3, 36, 36))
    sliced = PracticeNetwork(3, 36, 36, 4, (3, 36, 36))
    sliced.load_state_dict(full.state_dict())
    return full, sliced


def _mse_full(net, x, a, target):
    return ((net(x)[torch.arange(len(a)), a] - target) ** 2).mean()


def _mse_taken(net, x, a, target):
    return ((net.predict_taken(x, a) - target) ** 2).mean()


def test_taken_slice_accumulates_like_autograd_and_overwrites_after_set_to_none():
    full, sliced = _full_and_sliced()
    g = torch.Generator().manual_seed(1)
    batches = [
        (torch.rand(6, 3, 36, 36, generator=g), a, torch.rand(6, 3, 36, 36, generator=g))
        for a in (torch.tensor([0, 1, 1, 3, 0, 3]), torch.tensor([2, 2, 0, 2, 1, 1]))
    ]
    # Two backward passes without zeroing: the gradients add up, as autograd's do.
    for x, a, t in batches:
        _mse_full(full, x, a, t).backward()
        _mse_taken(sliced, x, a, t).backward()
    for p1, p2 in zip(full.parameters(), sliced.parameters(), strict=True):
        assert torch.allclose(p1.grad, p2.grad, rtol=1e-4, atol=1e-8)
    # set_to_none, then a batch without action 3: the kept buffer is overwritten, and
    # the absent action's block is zero (not the stale sum of the two batches above).
    full.zero_grad(set_to_none=True)
    sliced.zero_grad(set_to_none=True)
    x, a, t = batches[1]
    _mse_full(full, x, a, t).backward()
    _mse_taken(sliced, x, a, t).backward()
    w1, w2 = full.practice_head.weight.grad, sliced.practice_head.weight.grad
    assert torch.allclose(w1, w2, rtol=1e-4, atol=1e-8)
    assert torch.count_nonzero(w2[3]) == 0
    assert torch.count_nonzero(sliced.practice_head.bias.grad[3]) == 0
    assert torch.count_nonzero(w2[2]) > 0


def test_a_fresh_weight_gradient_is_the_plain_product_bit_for_bit():
    """The kept buffer is zeroed and ``addmm_``-ed (faster than ``mm(out=)`` under MKL):
    each present action's block is still exactly g[idx]^T h[idx], bit for bit, with
    ReLU zeros in h and signed gradients (so no -0.0 / +0.0 either)."""
    from practicecli.agent.networks import PracticeHead

    torch.manual_seed(3)
    head = PracticeHead(4, (3, 36, 36))
    for _ in range(2):  # the second pass writes into the kept buffer
        h = torch.relu(torch.randn(11, 512)).requires_grad_()
        a = torch.tensor([0, 1, 1, 3, 0, 3, 3, 1, 0, 3, 3])  # action 2 absent
        grad_out = torch.randn(11, 3, 36, 36)
        head.zero_grad(set_to_none=True)
        head.taken(h, a).backward(grad_out)
        g = grad_out.reshape(11, -1)
        for action in (0, 1, 3):
            idx = (a == action).nonzero(as_tuple=True)[0]
            want = torch.mm(g[idx].t(), h.detach()[idx])
            assert torch.equal(head.weight.grad[action].view(torch.int32), want.view(torch.int32))
        assert torch.count_nonzero(head.weight.grad[2]) == 0


def test_fast_practice_update_follows_the_plain_one():
    """Taken-action slice + fused Adam (the engine's path) against the plain PyTorch
    practice update (full head, default Adam): same losses and weights to 1e-5."""
    full, sliced = _full_and_sliced()
    plain_opt = torch.optim.Adam(full.parameters(), lr=1e-4)
    fast_opt = torch.optim.Adam(sliced.parameters(), lr=1e-4, fused=True)
    g = torch.Generator().manual_seed(2)
    for _ in range(5):
        x = torch.rand(8, 3, 36, 36, generator=g)
        a = torch.randint(0, 4, (8,), generator=g)
        t = torch.rand(8, 3, 36, 36, generator=g) * 2 - 1
        losses = []
        for net, opt, fn in ((full, plain_opt, _mse_full), (sliced, fast_opt, _mse_taken)):
            loss = fn(net, x, a, t)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
        assert abs(losses[0] - losses[1]) < 1e-5
    for (name, p1), (_, p2) in zip(full.named_parameters(), sliced.named_parameters(), strict=True):
        assert torch.allclose(p1, p2, rtol=0, atol=1e-5), name


def test_transfer_copies_exactly_the_named_tensors():
    torch.manual_seed(0)
    p = PracticeNetwork(3, 80, 80, 4, (3, 80, 80))
    q = QNetwork(3, 80, 80, 4)
    before = {k: v.clone() for k, v in q.state_dict().items()}
    copied = transfer_layers(p, q, ("conv1", "conv2", "conv3"))
    assert copied == [f"torso.conv{i}.{w}" for i in (1, 2, 3) for w in ("weight", "bias")]
    after = q.state_dict()
    src = p.state_dict()
    for k in after:
        if k in copied:
            assert torch.equal(after[k], src[k]) and not torch.equal(after[k], before[k])
        else:
            assert torch.equal(after[k], before[k]), k  # fc and q_head untouched


def test_frozen_layers_hold_across_updates():
    torch.manual_seed(0)
    q = QNetwork(3, 80, 80, 4)
    set_frozen(q, ("conv1", "conv2", "conv3"))
    opt = torch.optim.RMSprop(q.parameters(), lr=1e-2)
    conv = {k: v.clone() for k, v in q.state_dict().items() if "conv" in k}
    fc = q.torso.fc.weight.clone()
    for _ in range(3):
        opt.zero_grad()
        q(torch.rand(4, 3, 80, 80)).sum().backward()
        opt.step()
    for k, v in conv.items():
        assert torch.equal(q.state_dict()[k], v), k
    assert not torch.equal(q.torso.fc.weight, fc)


_UPDATES = """
import hashlib, os
import practicecli  # sets THP_MEM_ALLOC_ENABLE=1 unless it is set
import torch
from practicecli.agent import losses
from practicecli.agent.networks import PracticeNetwork, QNetwork

torch.set_num_threads(1)
torch.manual_seed(0)
digest = hashlib.sha256()
# the maze16 Q network (its fc gradient is 32 MiB) and the maze8 practice network (its
# head's gradient blocks are 39 MB): buffers far past the 2 MB where huge pages start
q = QNetwork(3, 160, 160, 4)
q_opt = torch.optim.RMSprop(q.parameters(), lr=1e-3, alpha=0.99, eps=1e-8)
p = PracticeNetwork(3, 80, 80, 4, (3, 80, 80))
p_opt = torch.optim.Adam(p.parameters(), lr=1e-4, fused=True)
for _ in range(2):
    x, a = torch.rand(8, 3, 160, 160), torch.randint(0, 4, (8,))
    loss = torch.nn.functional.huber_loss(q(x)[torch.arange(8), a], torch.rand(8))
    q_opt.zero_grad(set_to_none=True)
    loss.backward()
    q_opt.step()
    x, a, t = torch.rand(8, 3, 80, 80), torch.randint(0, 4, (8,)), torch.rand(8, 3, 80, 80)
    loss = losses.practice_loss(p.predict_taken(x, a), t)
    p_opt.zero_grad(set_to_none=True)
    loss.backward()
    p_opt.step()
for param in [*q.parameters(), *p.parameters()]:
    digest.update(param.detach().numpy().tobytes())
print(os.environ["THP_MEM_ALLOC_ENABLE"], digest.hexdigest())
"""


def test_huge_pages_are_on_by_default_and_change_no_bit():
    """Importing practicecli turns on PyTorch's huge-page allocation unless the user set
    it; a DQN and a practice update give the same bits with it on and off."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    outs = {}
    for value in (None, "0"):  # practicecli's default, and off
        env = {k: v for k, v in os.environ.items() if k != "THP_MEM_ALLOC_ENABLE"}
        if value is not None:
            env["THP_MEM_ALLOC_ENABLE"] = value
        proc = subprocess.run([sys.executable, "-c", _UPDATES], env=env, capture_output=True,
                              text=True, timeout=300, cwd=Path(__file__).parents[1])  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        outs[value] = proc.stdout.split()
    assert [outs[None][0], outs["0"][0]] == ["1", "0"]
    assert outs[None][1] == outs["0"][1]
    assert len(outs["0"][1]) == 64
