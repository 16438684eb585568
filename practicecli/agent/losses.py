"""The losses of the two tasks, as small functions with their equations."""

from __future__ import annotations

import torch
from torch.nn import functional as F


def td_target(
    rewards: torch.Tensor, next_q: torch.Tensor, terminated: torch.Tensor, gamma: float
) -> torch.Tensor:
    """y = r + γ (1 - terminated) max_a' Q_target(s', a')   (Eq. 2.2).

    Truncated transitions (time limit) are not terminal: they bootstrap.
    """
    return rewards + gamma * (1.0 - terminated.float()) * next_q.max(dim=1).values


def huber(prediction: torch.Tensor, target: torch.Tensor, delta: float) -> torch.Tensor:
    """Mean of L_δ(y, Q): ½(y-Q)² if |y-Q| ≤ δ, else δ|y-Q| - ½δ²   (Eq. 4.1)."""
    return F.huber_loss(prediction, target, delta=delta)


def state_difference(obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
    """Δs = s' - s on pixels scaled to [0, 1], so Δs lies in [-1, 1]."""
    return next_obs.float().div(255.0) - obs.float().div(255.0)


def practice_loss(predicted_taken: torch.Tensor, delta_s: torch.Tensor) -> torch.Tensor:
    """MSE between f(s)[a] and Δs, averaged over the batch and every pixel   (Eq. 3.1)."""
    return F.mse_loss(predicted_taken.float(), delta_s)
