"""The TD / RG / BSG / residual-phi family as one Bellman loss with placed stop-gradients.

With delta = Q(s,a) - r - gamma * max Q(s',.), every method descends
    g = 2/N sum delta * (w_p * dQ(s,a) - w_b * gamma * d max Q(s',.))
TD = (1, 0), RG = (1, 1), BSG = (0, 1), residual(phi) = (1, phi). Each term x is split as
w*x + (1-w)*stopgrad(x), which leaves the loss value itself the true Bellman residual.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class MethodWeights:
    """Gradient weights on the prediction Q(s,a) and on the bootstrap max Q(s',.)."""

    prediction: float
    bootstrap: float


def method_weights(name: str, phi: float = 0.5) -> MethodWeights:
    """The (w_prediction, w_bootstrap) of a named method."""
    table = {
        "td": MethodWeights(1.0, 0.0),
        "rg": MethodWeights(1.0, 1.0),
        "bsg": MethodWeights(0.0, 1.0),
        "residual": MethodWeights(1.0, float(phi)),
    }
    if name not in table:
        raise ValueError(f"unknown method {name!r}; choose one of: {', '.join(table)}")
    return table[name]


def _weighted(x: torch.Tensor, w: float) -> torch.Tensor:
    """w*x + (1-w)*stopgrad(x): the value of x, a w-scaled gradient."""
    if w == 1.0:
        return x
    if w == 0.0:
        return x.detach()
    return w * x + (1.0 - w) * x.detach()


def bellman_loss(
    q_sa: torch.Tensor,
    q_next: torch.Tensor,
    rewards: torch.Tensor,
    gamma: float,
    weights: MethodWeights,
    bootstrap_mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """Mean squared Bellman residual over the last axis; its gradient is the method's.

    q_sa: (..., N) Q(s_i, a_i); q_next: (..., N, A) Q(s'_i, .); rewards: (N,);
    bootstrap_mask: (N,) 1 where s' is bootstrapped, 0 where masked (terminal), or None.
    Leading axes (ensemble members) are kept: the result has shape (...).
    """
    v_next = q_next.max(dim=-1).values  # gradient flows to Q(s', argmax) only
    boot = _weighted(v_next, weights.bootstrap)
    if bootstrap_mask is not None:
        boot = boot * bootstrap_mask
    delta = _weighted(q_sa, weights.prediction) - rewards - gamma * boot
    return delta.square().mean(dim=-1)
