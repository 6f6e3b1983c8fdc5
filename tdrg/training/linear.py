"""The linear Q-function (`model=linear`): Q(s, .) = phi(s) W on the env's given features, and
K of them stacked as one module for stacked trials."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn


def linear_q(in_dim: int, n_actions: int) -> nn.Sequential:
    """One weight vector per action over the features, no bias (Baird's setting)."""
    return nn.Sequential(nn.Linear(in_dim, n_actions, bias=False))


BOOK_W0 = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 10.0, 1.0)
"""Sutton & Barto 2018, Figure 11.2: the initial weights of Baird's counterexample."""


def build_linear_q(
    in_dim: int, n_actions: int, seed: int, dtype: torch.dtype, init: str = "default"
) -> nn.Sequential:
    """The trial's linear Q: torch's default init under `seed` alone (as `build_qnet`), or
    `init="book"`: every action's weights at BOOK_W0 (Baird's 8 features; the seed unused)."""
    gen_state = torch.random.get_rng_state()
    torch.manual_seed(seed)
    try:
        net = linear_q(in_dim, n_actions)
    finally:
        torch.random.set_rng_state(gen_state)
    if init == "book":
        if in_dim != len(BOOK_W0):
            raise ValueError(f"model.init=book needs Baird's {len(BOOK_W0)} features, not {in_dim}")
        with torch.no_grad():
            net[0].weight.copy_(torch.tensor(BOOK_W0).expand(n_actions, in_dim))
    return net.to(dtype)


def is_linear(net: nn.Module) -> bool:
    """Whether `net` is a `linear_q` network."""
    mods = list(net) if isinstance(net, nn.Sequential) else []
    return len(mods) == 1 and isinstance(mods[0], nn.Linear) and mods[0].bias is None


class StackedLinear(nn.Module):
    """K linear Q-functions: `weight` (K, in, A); the same protocol as StackedMLP."""

    def __init__(self, weight: torch.Tensor) -> None:
        super().__init__()
        self.k, self.in_dim, self.n_actions = weight.shape
        self.weight = nn.Parameter(weight)

    @classmethod
    def from_members(cls, nets: Sequence[nn.Module]) -> StackedLinear:
        if not nets or not all(is_linear(n) for n in nets):
            raise ValueError("expected linear Q networks as built by tdrg.training.linear")
        with torch.no_grad():
            w = torch.stack([n[0].weight.T for n in nets]).clone()  # type: ignore[index]
        return cls(w)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x (U, in) shared by all members → Q (K, U, A)."""
        return torch.matmul(x.unsqueeze(0), self.weight)

    def copy_member_to(self, k: int, net: nn.Module) -> None:
        with torch.no_grad():
            net[0].weight.copy_(self.weight[k].T)  # type: ignore[index]

    def member(self, k: int) -> nn.Sequential:
        with torch.device("meta"):  # leaves torch's global RNG untouched
            net = linear_q(self.in_dim, self.n_actions)
        net = net.to_empty(device=self.weight.device).to(self.weight.dtype)
        self.copy_member_to(k, net)
        return net

    @torch.no_grad()
    def freeze_member(self, k: int, opt: torch.optim.Optimizer) -> None:
        """Zero member k's weights and optimiser moments: with zero gradients it stays put."""
        self.weight[k].zero_()
        for v in opt.state.get(self.weight, {}).values():
            if isinstance(v, torch.Tensor) and v.shape == self.weight.shape:
                v[k].zero_()


def stack_members(nets: Sequence[nn.Module]) -> nn.Module:
    """K members as one module: StackedLinear for linear Q networks, else StackedMLP."""
    if is_linear(nets[0]):
        return StackedLinear.from_members(nets)
    from tdrg.training.stacked import StackedMLP

    return StackedMLP.from_members(nets)  # type: ignore[arg-type]
