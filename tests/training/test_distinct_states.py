"""One pass over the distinct states gives the two-pass loss and gradient (TD and RG)."""

from __future__ import annotations

import pytest
import torch

from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.random_play import random_play
from tdrg.data.transitions import distinct
from tdrg.envs.classic import make_classic
from tdrg.envs.gridworld import GridWorld
from tdrg.training.gradients import bellman_loss, method_weights
from tdrg.training.offline import OfflineProblem
from tdrg.training.qnet import build_qnet

CPU = torch.device("cpu")


def two_pass(net, env, t, gamma, weights, dtype):
    """The plain way: Q over all N states s, then over all N next states s'."""
    s = torch.as_tensor(env.features(t.states), dtype=dtype)
    sp = torch.as_tensor(env.features(t.next_states), dtype=dtype)
    a = torch.as_tensor(t.actions)
    r = torch.as_tensor(t.rewards, dtype=dtype)
    q_sa = net(s)[torch.arange(len(a)), a]
    return bellman_loss(q_sa, net(sp), r, gamma, weights)


def grads(net, loss):
    return torch.cat([g.reshape(-1) for g in torch.autograd.grad(loss, list(net.parameters()))])


@pytest.mark.parametrize("method", ["td", "rg", "bsg"])
@pytest.mark.parametrize(
    ("name", "dtype", "tol"),
    [("gridworld", torch.float64, 1e-12), ("cartpole", torch.float32, 1e-5)],
)
def test_distinct_form_equals_two_passes(method, name, dtype, tol) -> None:
    env = GridWorld() if name == "gridworld" else make_classic("cartpole")
    t = grid_dataset(env) if name == "gridworld" else random_play("cartpole", 100, 20)
    net = build_qnet(env.feature_dim, [32, 32], env.n_actions, seed=0, dtype=dtype)
    w = method_weights(method)
    d = distinct(t)
    assert len(d.states) < 2 * len(t)
    problem = OfflineProblem.build(d, env, 0.9, "bootstrap", CPU, dtype)
    fast, plain = problem.loss(net, w), two_pass(net, env, t, 0.9, w, dtype)
    assert fast.item() == pytest.approx(plain.item(), rel=tol)
    g_fast, g_plain = grads(net, fast), grads(net, plain)
    assert ((g_fast - g_plain).norm() / g_plain.norm()).item() < tol  # up to reassociation


@pytest.mark.parametrize("method", ["td", "rg"])
def test_two_pass_problem_is_the_plain_way(method) -> None:
    """The `two_pass` layout (the paper's code, a plain baseline) is the plain loss exactly."""
    env = GridWorld()
    t = grid_dataset(env)
    net = build_qnet(env.feature_dim, [32, 32], env.n_actions, seed=0, dtype=torch.float64)
    w = method_weights(method)
    problem = OfflineProblem.build(
        distinct(t), env, 0.9, "bootstrap", CPU, torch.float64, layout="two_pass"
    )
    assert problem.two_pass and len(problem.x) == 2 * len(t)
    mine, plain = problem.loss(net, w), two_pass(net, env, t, 0.9, w, torch.float64)
    assert mine.item() == plain.item()
    g_mine, g_plain = grads(net, mine), grads(net, plain)
    assert ((g_mine - g_plain).norm() / g_plain.norm()).item() < 1e-12


@pytest.mark.parametrize("method", ["td", "rg"])
def test_joined_layout_is_one_pass_over_both_halves(method) -> None:
    """The `joined` layout runs [s; s'] through the net once and gives the plain loss."""
    env = GridWorld()
    t = grid_dataset(env)
    net = build_qnet(env.feature_dim, [32, 32], env.n_actions, seed=0, dtype=torch.float64)
    w = method_weights(method)
    problem = OfflineProblem.build(
        distinct(t), env, 0.9, "bootstrap", CPU, torch.float64, layout="joined"
    )
    assert not problem.two_pass and len(problem.x) == 2 * len(t)
    mine, plain = problem.loss(net, w), two_pass(net, env, t, 0.9, w, torch.float64)
    assert mine.item() == pytest.approx(plain.item(), rel=1e-12)
    g_mine, g_plain = grads(net, mine), grads(net, plain)
    assert ((g_mine - g_plain).norm() / g_plain.norm()).item() < 1e-12


def test_unknown_layout_is_refused() -> None:
    env = GridWorld()
    with pytest.raises(ValueError, match="unknown row layout"):
        OfflineProblem.build(
            distinct(grid_dataset(env)), env, 0.9, "bootstrap", CPU, torch.float64, layout="x"
        )
