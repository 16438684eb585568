from __future__ import annotations

import torch

from practicecli.networks import (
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
