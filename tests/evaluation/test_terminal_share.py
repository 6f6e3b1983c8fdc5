"""The backward-semi share of RG's move of the terminal cells' values, on cases whose answer
is known: a tabular model (no shared weight: only the backward-semi part reaches a terminal
cell), the split adding up to RG's own gradient, and the share's arithmetic."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from tdrg.data.transitions import DistinctStates
from tdrg.envs.gridworld import GridWorld
from tdrg.evaluation.terminal_share import TerminalShare, backward_share, terminal_parts
from tdrg.training.gradients import MethodWeights, bellman_loss
from tdrg.training.qnet import mlp


def every_move(world: GridWorld) -> DistinctStates:
    """Every (cell, action) of the non-terminal cells once, as the product-set dataset holds
    them: terminal cells appear only as next states."""
    cells = world.nonterminal_states
    s = np.repeat(cells, 4)
    a = np.tile(np.arange(4), len(cells))
    nxt = world.next_state_table[s, a]
    return DistinctStates(
        states=world.as_states(np.arange(world.n_states)),
        s_idx=s.astype(np.int64),
        next_idx=nxt.astype(np.int64),
        actions=a.astype(np.int64),
        rewards=world.reward_table[s, a].astype(np.float64),
        terminated=world.terminal_mask[nxt],
        truncated=np.zeros(len(s), dtype=bool),
    )


def test_in_a_tabular_model_only_the_backward_semi_part_moves_a_terminal_value() -> None:
    world = GridWorld()
    torch.manual_seed(0)
    net = nn.Linear(world.n_states, 4, bias=False).double()  # one weight row per cell
    parts = terminal_parts(net, world, every_move(world), 0.95, "bootstrap")
    assert parts.shape == (4, 2)  # three traps and the goal
    assert np.all(parts[:, 0] == 0.0)  # no terminal cell is ever s_i: TD's part never reaches it
    assert np.all(parts[:, 1] != 0.0)
    assert backward_share(parts) == 1.0
    masked = terminal_parts(net, world, every_move(world), 0.95, "mask")  # no bootstrap there
    assert np.all(masked == 0.0) and np.isnan(backward_share(masked))  # nothing moves them


def test_the_two_parts_add_up_to_rgs_own_change_of_each_terminal_value() -> None:
    world = GridWorld()
    torch.manual_seed(3)
    net = mlp(world.feature_dim, [16, 16], 4).double()
    data = every_move(world)
    parts = terminal_parts(net, world, data, 0.95, "bootstrap")
    x = torch.as_tensor(world.features(data.states), dtype=torch.float64)
    q = net(x)
    loss = bellman_loss(
        q[data.s_idx, data.actions],
        q[data.next_idx],
        torch.as_tensor(data.rewards),
        0.95,
        MethodWeights(1.0, 1.0),
    )
    g = torch.autograd.grad(loss, list(net.parameters()))
    cells = np.flatnonzero(world.terminal_mask)
    v = net(torch.as_tensor(world.features(world.as_states(cells)), dtype=torch.float64))
    for i in range(len(cells)):
        dv = torch.autograd.grad(v[i].max(), list(net.parameters()), retain_graph=True)
        rg = float(sum((a * b).sum() for a, b in zip(dv, g, strict=True)))
        assert parts[i].sum() == pytest.approx(rg, rel=1e-10, abs=1e-14)
    assert np.all(parts[:, 0] != 0.0)  # shared weights: the semi part moves them too
    assert 0.0 < backward_share(parts) < 1.0


def test_the_share_is_the_mean_over_cells_that_move() -> None:
    assert backward_share(np.array([[0.0, 1.0], [1.0, 0.0]])) == 0.5
    assert backward_share(np.array([[-1.0, 3.0], [0.0, 0.0]])) == 0.75  # a still cell left out
    assert np.isnan(backward_share(np.zeros((2, 2))))


def test_the_measurement_resumes_to_the_same_mean() -> None:
    world = GridWorld()
    torch.manual_seed(1)
    net = mlp(world.feature_dim, [8], 4).double()
    data = every_move(world)
    point = type("P", (), {"data": data})()
    whole, first = TerminalShare(world, 0.95, "bootstrap"), TerminalShare(world, 0.95, "bootstrap")
    for m in (whole, first):
        m.at(net, point)
    again = TerminalShare(world, 0.95, "bootstrap")
    again.load_state_dict(first.state_dict())
    for m in (whole, again):
        with torch.no_grad():
            net[0].weight.mul_(1.0)  # same net, a second point
        m.at(net, point)
    a = whole.final(net, point).metrics["terminal_bsg_share_mean"]
    assert a == again.final(net, point).metrics["terminal_bsg_share_mean"]
    assert 0.0 < a < 1.0
