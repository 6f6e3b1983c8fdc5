"""The Q-network: a ReLU MLP with one output per action, and its init fingerprint."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

import torch
from torch import nn


def mlp(in_dim: int, hidden: Sequence[int], n_actions: int) -> nn.Sequential:
    """Fully connected ReLU network in_dim -> hidden... -> n_actions (the paper: 512-1024-1024)."""
    layers: list[nn.Module] = []
    width = in_dim
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, n_actions))
    return nn.Sequential(*layers)


INITS = ("default", "xavier")
"""Weight inits: torch's nn.Linear default (Kaiming-uniform, a = sqrt(5); the paper leaves it
open) | Glorot-uniform weights with zero biases."""


def build_qnet(
    in_dim: int,
    hidden: Sequence[int],
    n_actions: int,
    seed: int,
    dtype: torch.dtype,
    init: str = "default",
) -> nn.Sequential:
    """The trial's network: its initial parameters depend on `seed` and `init` alone (not on
    the method)."""
    gen_state = torch.random.get_rng_state()
    torch.manual_seed(seed)
    try:
        net = mlp(in_dim, hidden, n_actions)
        if init == "xavier":
            for m in net:
                if isinstance(m, nn.Linear):
                    nn.init.xavier_uniform_(m.weight)
                    nn.init.zeros_(m.bias)
    finally:
        torch.random.set_rng_state(gen_state)
    return net.to(dtype)


def fingerprint(module: nn.Module) -> str:
    """A short hash of the parameters' bytes: equal fingerprints mean identical parameters."""
    return state_fingerprint(module.state_dict())


def state_fingerprint(state: dict[str, torch.Tensor]) -> str:
    """`fingerprint` of a state_dict (e.g. one loaded from a run's `model/state_dict.pt`)."""
    h = hashlib.sha256()
    for name, p in state.items():
        h.update(name.encode())
        h.update(p.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:16]


def load_weights(net: nn.Module, state: dict[str, torch.Tensor]) -> None:
    """Copy `state` into `net` at the net's dtype (a warm start: `init.from_run`); ValueError
    naming both shapes when the architectures differ."""
    mine = {k: tuple(v.shape) for k, v in net.state_dict().items()}
    theirs = {k: tuple(v.shape) for k, v in state.items()}
    if mine != theirs:
        raise ValueError(f"another shape ({theirs}) than this run's network ({mine})")
    ref = next(iter(net.state_dict().values()))
    net.load_state_dict({k: v.to(ref.dtype) for k, v in state.items()})
