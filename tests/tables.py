"""Hand-built Q functions for tests: networks whose policy and values are known exactly."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from tdrg.envs.gridworld import GridWorld, value_iteration


class TableQ(nn.Module):
    """Q(s, ·) = table[s] for a one-hot input: a network whose policy and values are known."""

    def __init__(self, table: np.ndarray) -> None:
        super().__init__()
        self.table = nn.Parameter(torch.as_tensor(table, dtype=torch.float64))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x @ self.table


def qstar_table(world: GridWorld, gamma: float = 0.95) -> np.ndarray:
    """Q* = r + γ V*(s'); terminal rows 0."""
    v, _ = value_iteration(world, gamma)
    q = world.reward_table + gamma * v[world.next_state_table]
    q[world.terminal_mask] = 0.0
    return q
