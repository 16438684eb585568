"""The losses (TD target, Huber, the practice MSE and its state difference), pinned by
hand-computed values."""

from __future__ import annotations

import pytest
import torch

from practicecli.agent import losses


def test_td_target_by_hand():
    # y = r + γ (1 - done) max Q(s'): 1 + 0.9 * 3 = 3.7; terminal: -5 + 0 = -5;
    # truncated transitions are not terminal, so they bootstrap: -1 + 0.9 * 2 = 0.8
    r = torch.tensor([1.0, -5.0, -1.0])
    next_q = torch.tensor([[3.0, 1.0], [10.0, 2.0], [-4.0, 2.0]])
    done = torch.tensor([False, True, False])
    y = losses.td_target(r, next_q, done, gamma=0.9)
    assert torch.allclose(y, torch.tensor([3.7, -5.0, 0.8]))


def test_huber_by_hand():
    # |e| = 0.5 <= 1: 0.5 * 0.25 = 0.125; |e| = 3: 3 - 0.5 = 2.5; mean = 1.3125
    q = torch.tensor([0.5, 3.0])
    y = torch.tensor([0.0, 0.0])
    assert losses.huber(q, y, delta=1.0).item() == pytest.approx(1.3125)
    # δ = 2: |e| = 3: 2 * 3 - 2 = 4; |e| = 0.5: 0.125; mean = 2.0625
    assert losses.huber(q, y, delta=2.0).item() == pytest.approx(2.0625)


def test_state_difference_is_one_everywhere():
    s = torch.zeros(2, 3, 4, 4, dtype=torch.uint8)
    s2 = torch.full((2, 3, 4, 4), 255, dtype=torch.uint8)
    assert torch.equal(losses.state_difference(s, s2), torch.ones(2, 3, 4, 4))
    assert torch.equal(losses.state_difference(s2, s), -torch.ones(2, 3, 4, 4))


def test_practice_loss_by_hand():
    # prediction 0.5 everywhere against Δs = 1: squared error 0.25 everywhere
    pred = torch.full((2, 3, 4, 4), 0.5)
    assert losses.practice_loss(pred, torch.ones(2, 3, 4, 4)).item() == pytest.approx(0.25)
