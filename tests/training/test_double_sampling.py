"""method=rg_ds: the double-sampling gradient over the draws of each (s, a), against the
squared mean residual it should descend, and what it converges to under slip."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tdrg.config import Config, EnvConfig, EvalConfig, MethodConfig, TrainConfig, validate
from tdrg.data.grid_dataset import grid_dataset, slip_dataset
from tdrg.data.transitions import distinct
from tdrg.envs.gridworld import GridWorld
from tdrg.training import api
from tdrg.training.gradients import bellman_loss, double_sample_loss, method_weights


def test_gradient_is_every_independent_pair_of_draws() -> None:
    """Σ over pairs (j, k) of one group of δ_j dδ_k / K_g, summed over groups, over N."""
    torch.manual_seed(0)
    n, groups = 9, torch.tensor([0, 0, 0, 1, 1, 2, 2, 2, 2])
    theta = torch.randn(n, requires_grad=True)  # q_sa = theta, independent per row
    q_next = torch.randn(n, 3)
    r = torch.randn(n)
    loss = double_sample_loss(theta, q_next, r, 0.9, groups, 3)
    (g,) = torch.autograd.grad(loss, theta)
    delta = (theta - r - 0.9 * q_next.max(-1).values).detach()
    want = torch.zeros(n)
    for grp in range(3):
        rows = (groups == grp).nonzero().view(-1)
        k = len(rows)
        for j in rows:  # dδ_k/dθ_k = 1: row k gets Σ_j δ_j / K_g
            want[rows] += delta[j] / k
    torch.testing.assert_close(g, 2 * want / n)
    torch.testing.assert_close(loss, delta.square().mean())  # logged: the sample residual


def test_with_one_draw_per_pair_it_is_rg() -> None:
    env = GridWorld()
    d = distinct(grid_dataset(env))
    torch.manual_seed(1)
    q = torch.randn(len(d.states), 4, requires_grad=True)
    s, a, nx = map(torch.as_tensor, (d.s_idx, d.actions, d.next_idx))
    r = torch.as_tensor(d.rewards, dtype=torch.float32)
    rg = bellman_loss(q[s, a], q[nx], r, 0.95, method_weights("rg"))
    ds = double_sample_loss(q[s, a], q[nx], r, 0.95, torch.arange(len(a)), len(a))
    (g1,), (g2,) = torch.autograd.grad(rg, q), torch.autograd.grad(ds, q)
    torch.testing.assert_close(g1, g2)


def slip_cfg(method: str) -> Config:
    return validate(
        Config(
            env=EnvConfig(name="gridworld", gamma=0.95, slip=0.3),
            method=MethodConfig(name=method, terminal="mask"),
            train=TrainConfig(
                steps=1500,
                lr=3e-3,
                lr_decay=1.0,
                lr_decay_every=500,
                hidden=[32, 32],
                log_every=100,
                progress=False,
            ),
            eval=EvalConfig(every=0),
            gamma=0.95,
        )
    )


def values(method: str) -> np.ndarray:
    env = GridWorld(slip=0.3)
    got = []
    api.train_config(
        slip_cfg(method), env, slip_dataset(env, 10, 0), on_learner=lambda le: got.append(le)
    )
    net = got[0].nets[0]
    with torch.no_grad():
        q = net(torch.as_tensor(env.features(env.as_states(np.arange(env.n_states)))))
    return q.max(-1).values.double().numpy()


@pytest.mark.slow
def test_under_slip_rg_ds_lands_near_td_and_rg_does_not() -> None:
    cells = GridWorld().nonterminal_states
    td, rg, ds = values("td"), values("rg"), values("rg_ds")
    assert np.abs(ds - td)[cells].max() < 0.1 < np.abs(rg - td)[cells].max()


def test_rg_ds_config_marks_the_dataset() -> None:
    assert slip_cfg("rg_ds").data.second_next and not slip_cfg("rg").data.second_next
