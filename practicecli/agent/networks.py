"""Networks of thesis Fig. 4.1: the Nature-DQN torso with a Q head or a practice head.

Both networks name their layers the same way, so that a layer transfer is a list of
names: ``conv1``, ``conv2``, ``conv3`` (the torso's convolutions) and ``fc`` (the
512-unit dense layer). The heads (``q_head``, ``practice_head``) never move.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

TRANSFERABLE_LAYERS = ("conv1", "conv2", "conv3", "fc")
LAYER_GROUPS = {"conv": ("conv1", "conv2", "conv3"), "dense": ("fc",)}


def conv_output_hw(height: int, width: int) -> tuple[int, int]:
    """Spatial size after the three Nature-DQN convolutions (no padding)."""
    for kernel, stride in ((8, 4), (4, 2), (3, 1)):
        height = (height - kernel) // stride + 1
        width = (width - kernel) // stride + 1
    return height, width


class Torso(nn.Module):
    """3 conv layers (32 8x8/4, 64 4x4/2, 64 3x3/1, ReLU) and one dense layer (512, ReLU).

    Input: float pixels in [0, 1], shape (batch, channels, height, width).
    """

    def __init__(self, in_channels: int, height: int, width: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(in_channels, 32, kernel_size=8, stride=4)
        self.conv2 = nn.Conv2d(32, 64, kernel_size=4, stride=2)
        self.conv3 = nn.Conv2d(64, 64, kernel_size=3, stride=1)
        h, w = conv_output_hw(height, width)
        if h < 1 or w < 1:
            raise ValueError(f"observation {height}x{width} is too small for the Nature-DQN torso")
        self.fc = nn.Linear(64 * h * w, 512)

    def features(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """Activations after each layer's ReLU, for the activation figures."""
        a1 = F.relu(self.conv1(x))
        a2 = F.relu(self.conv2(a1))
        a3 = F.relu(self.conv3(a2))
        a4 = F.relu(self.fc(a3.flatten(1)))
        return {"conv1": a1, "conv2": a2, "conv3": a3, "fc": a4}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = F.relu(self.conv1(x))
        x = F.relu(self.conv2(x))
        x = F.relu(self.conv3(x))
        return F.relu(self.fc(x.flatten(1)))


class QNetwork(nn.Module):
    """Torso + Linear(512, |A|): Q-values for every action."""

    def __init__(self, in_channels: int, height: int, width: int, num_actions: int) -> None:
        super().__init__()
        self.torso = Torso(in_channels, height, width)
        self.q_head = nn.Linear(512, num_actions)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.q_head(self.torso(x))


class _TakenActionLinear(torch.autograd.Function):
    """y[i] = W[a_i] h[i] + b[a_i]: only the taken action's block of the practice head.

    W has shape (|A|, D, 512), b (|A|, D). Forward and backward group the batch by
    action, so the cost is that of one action's block per sample instead of |A|;
    the gradients equal those of the full head followed by selecting slice a_i,
    because the loss does not depend on the other slices (tests check this).

    Two measured choices (``practice bench practice``, maze 8x8, 2 CPU cores):
    the forward is computed as W[a] h^T (D x 512 times 512 x n), 25% faster than
    h W[a]^T for the few rows of a block; and the weight and bias gradients are
    written straight into ``.grad`` in a buffer the head keeps, instead of a fresh
    (|A|, D, 512) tensor that autograd would then add in: that allocation, its page
    faults and the zeroing cost as much as the Adam step. Semantics are autograd's:
    an existing ``.grad`` is accumulated into; after ``zero_grad(set_to_none=True)``
    the kept buffer is overwritten (so do not hold on to a ``.grad`` without a clone).
    A third: a fresh weight gradient is a zeroed block plus ``addmm_``, not ``mm(out=)``:
    MKL's beta=1 path is the faster one on one thread (the timings are in docs/results.md,
    ``benchmarks/practice_parts.py`` remeasures them), with every bit the same (the product
    sums the group's few rows in order from zero, then adds the block: 0 + x is x;
    ``benchmarks/rows_unchanged.py``).
    """

    @staticmethod
    def forward(  # type: ignore[override]
        ctx: Any,
        h: torch.Tensor,
        weight: torch.Tensor,
        bias: torch.Tensor,
        actions: torch.Tensor,
        head: PracticeHead,
    ) -> torch.Tensor:
        # Under bf16 autocast h arrives in bf16: compute in h's dtype, keep fp32 weights.
        out = h.new_empty((h.shape[0], weight.shape[1]))
        groups = []
        for a in torch.unique(actions).tolist():
            idx = (actions == a).nonzero(as_tuple=True)[0]
            w, b = weight[a].to(h.dtype), bias[a].to(h.dtype)
            out[idx] = torch.addmm(b[:, None], w, h[idx].t()).t()
            groups.append((a, idx))
        ctx.groups = groups
        ctx.head = head
        ctx.save_for_backward(h, weight)
        return out

    @staticmethod
    def backward(ctx: Any, grad_out: torch.Tensor) -> Any:  # type: ignore[override]
        h, weight = ctx.saved_tensors
        head: PracticeHead = ctx.head
        grad_h = None
        if ctx.needs_input_grad[0]:
            grad_h = h.new_zeros(h.shape)
        params = {"weight": ctx.needs_input_grad[1], "bias": ctx.needs_input_grad[2]}
        grads = {name: head.grad_buffer(name) for name, needed in params.items() if needed}
        seen = set()
        for a, idx in ctx.groups:
            g = grad_out[idx]
            seen.add(a)
            if grad_h is not None:
                grad_h[idx] = (g @ weight[a].to(g.dtype)).to(h.dtype)
            gw = g.t().to(weight.dtype)
            if "weight" in grads:
                buf, fresh = grads["weight"]
                if fresh:  # 0 + (g^T h) is g^T h bit for bit, and MKL's beta=1 path is
                    buf[a].zero_()  # faster than its beta=0 one (see the docstring)
                buf[a].addmm_(gw, h[idx].to(weight.dtype))
            if "bias" in grads:
                buf, fresh = grads["bias"]
                if fresh:
                    torch.sum(gw, dim=1, out=buf[a])
                else:
                    buf[a] += gw.sum(1)
        for buf, fresh in grads.values():
            if fresh:  # blocks of actions absent from the batch get no gradient
                for a in range(buf.shape[0]):
                    if a not in seen:
                        buf[a].zero_()
        return grad_h, None, None, None, None


class PracticeHead(nn.Module):
    """The literal head of docs/methods.md: one Linear(512, |A| * prod(state shape)).

    Parameters are stored as (|A|, D, 512) and (|A|, D), which is the same matrix as
    ``nn.Linear(512, |A|*D)`` reshaped, so ``full`` gives f(s) for every action and
    ``taken`` gives f(s)[a] without computing the other actions' blocks.
    """

    def __init__(self, num_actions: int, state_shape: Sequence[int]) -> None:
        super().__init__()
        self.num_actions = num_actions
        self.state_shape = tuple(int(d) for d in state_shape)
        d = math.prod(self.state_shape)
        self.weight = nn.Parameter(torch.empty(num_actions, d, 512))
        self.bias = nn.Parameter(torch.empty(num_actions, d))
        # nn.Linear's default initialisation, fan_in = 512.
        bound = 1.0 / math.sqrt(512)
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)
        self._grad_store: dict[str, torch.Tensor] = {}

    def grad_buffer(self, name: str) -> tuple[torch.Tensor, bool]:
        """``(param.grad, fresh)``: the gradient to write ``name``'s into; ``fresh`` when it
        held no gradient, so it is to be overwritten (from the kept buffer) rather than
        added to."""
        param = getattr(self, name)
        if param.grad is not None:
            return param.grad, False
        buf = self._grad_store.get(name)
        if buf is None or buf.shape != param.shape or buf.device != param.device:
            buf = self._grad_store[name] = torch.empty_like(param)
        param.grad = buf
        return buf, True

    def full(self, h: torch.Tensor) -> torch.Tensor:
        """f(s) for every action: (batch, |A|, *state_shape)."""
        w = self.weight.reshape(-1, 512)
        out = F.linear(h, w, self.bias.reshape(-1))
        return out.reshape(h.shape[0], self.num_actions, *self.state_shape)

    def taken(self, h: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """f(s)[a] for the taken actions only: (batch, *state_shape)."""
        out = _TakenActionLinear.apply(h, self.weight, self.bias, actions, self)
        return out.reshape(h.shape[0], *self.state_shape)


class PracticeNetwork(nn.Module):
    """Torso + practice head predicting Δs = s' - s for every action (Eq. 3.1)."""

    def __init__(
        self,
        in_channels: int,
        height: int,
        width: int,
        num_actions: int,
        target_shape: Sequence[int],
    ) -> None:
        super().__init__()
        self.torso = Torso(in_channels, height, width)
        self.practice_head = PracticeHead(num_actions, target_shape)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.practice_head.full(self.torso(x))

    def predict_taken(self, x: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.practice_head.taken(self.torso(x), actions)


def layer_parameters(net: nn.Module, layer: str) -> dict[str, nn.Parameter]:
    """The parameters of one named torso layer (``conv1`` ... ``fc``)."""
    if layer not in TRANSFERABLE_LAYERS:
        raise KeyError(f"unknown layer {layer!r} (valid: {', '.join(TRANSFERABLE_LAYERS)})")
    torso = net.torso  # type: ignore[union-attr]
    module = getattr(torso, layer)
    return dict(module.named_parameters())


@torch.no_grad()
def transfer_layers(source: nn.Module, dest: nn.Module, layers: Sequence[str]) -> list[str]:
    """Copy the named torso layers' tensors from ``source`` into ``dest`` (Eq. 4.2, 4.3).

    Returns the qualified names of the tensors copied; nothing else is touched.
    """
    copied = []
    for layer in layers:
        src = layer_parameters(source, layer)
        dst = layer_parameters(dest, layer)
        for name, tensor in src.items():
            dst[name].copy_(tensor)
            copied.append(f"torso.{layer}.{name}")
    return copied


def set_frozen(net: nn.Module, layers: Sequence[str], frozen: bool = True) -> None:
    """Lock (or unlock) the named torso layers: no gradient, so no optimizer update."""
    for layer in layers:
        for p in layer_parameters(net, layer).values():
            p.requires_grad_(not frozen)
