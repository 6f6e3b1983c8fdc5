"""Grid World: how much of RG's move of the terminal cells' values comes from its backward-semi
part. The paper (line 565): "TD does not use the gradient at the terminal state to update the
parameter, therefore, the backward-semi gradient dominates the value change in terminal states."

RG's full-batch gradient is the semi-gradient (TD's) plus the backward-semi gradient (BSG's):
g_rg = g_semi + g_bsg (tdrg/training/gradients.py). A step −η·g changes a terminal cell's
value V(T) = max_a Q(T, a) by −η·∇V(T)·g to first order, which splits as c_semi + c_bsg with
c = ∇V(T)·g_part. The share |c_bsg| / (|c_semi| + |c_bsg|), averaged over the goal and the
traps, is 1 where only the backward-semi part moves them and 0 where only the semi part does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import nn

from tdrg.data.transitions import DistinctStates
from tdrg.evaluation.measurements import Measurement, Outputs, Point
from tdrg.training.gradients import MethodWeights
from tdrg.training.offline import OfflineProblem

SEMI, BACKWARD = MethodWeights(1.0, 0.0), MethodWeights(0.0, 1.0)


def _dot(a: tuple[torch.Tensor, ...], b: tuple[torch.Tensor, ...]) -> float:
    return float(sum((x * y).sum() for x, y in zip(a, b, strict=True)))


def terminal_parts(
    net: nn.Module,
    world: Any,
    data: DistinctStates,
    gamma: float,
    terminal: str,
) -> np.ndarray:
    """(T, 2): per terminal cell, (c_semi, c_bsg) = ∇V(T) · (the semi-gradient, the
    backward-semi gradient) of the Bellman loss over `data`, at `net`'s parameters."""
    params = [p for p in net.parameters()]
    dtype, device = params[0].dtype, params[0].device
    problem = OfflineProblem.build(data, world, gamma, terminal, device, dtype)
    cells = np.flatnonzero(world.terminal_mask)
    x_cells = torch.as_tensor(world.features(world.as_states(cells)), dtype=dtype, device=device)
    with torch.enable_grad():
        grads = [torch.autograd.grad(problem.loss(net, w), params) for w in (SEMI, BACKWARD)]
        v = net(x_cells).max(dim=-1).values
        out = np.zeros((len(cells), 2))
        for i in range(len(cells)):
            dv = torch.autograd.grad(v[i], params, retain_graph=True)
            out[i] = [_dot(dv, grads[0]), _dot(dv, grads[1])]
    return out


def backward_share(parts: np.ndarray) -> float:
    """The mean over terminal cells of |c_bsg| / (|c_semi| + |c_bsg|) (cells where neither
    part moves the value are left out; NaN if none is left)."""
    size = np.abs(parts)
    total = size.sum(axis=1)
    moved = total > 0
    return float(np.mean(size[moved, 1] / total[moved])) if moved.any() else float("nan")


class TerminalShare(Measurement):
    """The backward-semi share of the terminal cells' change at every evaluation point
    (`terminal_bsg_share`), and its mean over the points at the end."""

    def __init__(self, world: Any, gamma: float, terminal: str) -> None:
        self.world, self.gamma, self.terminal = world, gamma, terminal
        self._shares: list[float] = []

    def at(self, net: nn.Module, point: Point) -> dict[str, float]:
        parts = terminal_parts(net, self.world, point.data, self.gamma, self.terminal)
        share = backward_share(parts)
        self._shares.append(share)
        return {"terminal_bsg_share": share}

    def state_dict(self) -> dict[str, Any]:
        return {"shares": list(self._shares)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._shares = [float(s) for s in state["shares"]]

    def final(self, net: nn.Module, point: Point) -> Outputs:
        shares = np.asarray(self._shares, dtype=float)
        shares = shares[np.isfinite(shares)]
        mean = float(shares.mean()) if shares.size else float("nan")
        return Outputs(metrics={"terminal_bsg_share_mean": mean})
