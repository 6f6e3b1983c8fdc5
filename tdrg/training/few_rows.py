"""A ReLU MLP's forward and backward over a few rows, with the matmul layouts fastest on CPU.

For a handful of rows h (U ≤ 64) and a wide layer W, MKL runs W @ hᵀ and dy @ W about twice
as fast as nn.Linear's h @ Wᵀ and Wᵀ-side products (docs/performance.md), and one autograd
node per net replaces one per layer. Paper-width Grid World (15 distinct states) is this case.
The numbers equal `net(x)`'s up to float reassociation (tests/trainers/test_few_rows.py).
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

MAX_ROWS = 64
"""Above this many rows nn.Linear's own layout is as fast or faster (measured, 1 thread)."""


def linear_layers(net: nn.Module) -> list[nn.Linear] | None:
    """The Linear layers of a Linear-ReLU-...-Linear nn.Sequential with biases, else None."""
    if not isinstance(net, nn.Sequential) or len(net) % 2 == 0:
        return None
    layers = list(net)
    for i, m in enumerate(layers):
        ok = isinstance(m, nn.Linear) and m.bias is not None if i % 2 == 0 else type(m) is nn.ReLU
        if not ok:
            return None
    return layers[0::2]  # type: ignore[return-value]


class _ReluMLP(torch.autograd.Function):
    """Activations kept transposed (features × rows); gradients by hand."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, *params: torch.Tensor) -> torch.Tensor:
        weights, biases = params[0::2], params[1::2]
        h = x.t().contiguous()
        inputs = [h]  # the input of every layer, transposed
        for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
            h = torch.addmm(b[:, None], w, h)
            if i < len(weights) - 1:
                h = h.relu_()
                inputs.append(h)
        ctx.save_for_backward(*inputs, *weights)
        ctx.n_layers = len(weights)
        return h.t()

    @staticmethod
    def backward(ctx: Any, dq: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        saved = ctx.saved_tensors
        n = ctx.n_layers
        inputs, weights = saved[:n], saved[n:]
        grads: list[torch.Tensor | None] = [None] * (2 * n)
        dz = dq.t().contiguous()  # d loss / d pre-activation, transposed (out × rows)
        for i in range(n - 1, -1, -1):
            grads[2 * i] = dz @ inputs[i].t()
            grads[2 * i + 1] = dz.sum(dim=1)
            if i > 0:
                dz = (dz.t() @ weights[i]).t() * (inputs[i] > 0)
        return (None, *grads)


def mlp_forward(net: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """`net(x)`, through the few-rows path when `net` is a plain ReLU MLP on a CPU batch of at
    most MAX_ROWS rows that needs no gradient with respect to x; otherwise `net(x)` itself."""
    if x.dim() != 2 or x.shape[0] > MAX_ROWS or x.device.type != "cpu" or x.requires_grad:
        return net(x)
    layers = linear_layers(net)
    if layers is None:
        return net(x)
    params = [t for layer in layers for t in (layer.weight, layer.bias)]
    return _ReluMLP.apply(x, *params)
