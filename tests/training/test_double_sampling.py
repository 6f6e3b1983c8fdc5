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


def _independent_pairs_loss(q_sa, q_next, r, gamma, n):
    """Baird's estimator for one (s, a) with n draws: the mean over pairs j != k of δ_j δ_k
    (times n rows), whose gradient is the mean of δ_j dδ_k over those pairs."""
    delta = q_sa - r - gamma * q_next.max(-1).values
    return (delta.sum().square() - delta.square().sum()) / (n - 1)


def _expected_gradients(n_draws: int, p: float, gamma: float = 0.9) -> tuple:
    """One (s, a) whose next state is 1 (prob p) or 2, every sequence of n_draws draws exactly
    weighted: (E[rg_ds gradient], E[Baird's j != k gradient], the true MSBE gradient), over
    theta = (Q(s, a), V(1), V(2)), each per row."""
    import itertools

    theta = torch.tensor([0.3, 1.0, -0.5], dtype=torch.float64, requires_grad=True)
    e_ds, e_jk = torch.zeros(3, dtype=torch.float64), torch.zeros(3, dtype=torch.float64)
    groups = torch.zeros(n_draws, dtype=torch.long)
    r = torch.zeros(n_draws, dtype=torch.float64)
    for seq in itertools.product((1, 2), repeat=n_draws):
        w = float(np.prod([p if x == 1 else 1 - p for x in seq]))
        q_next = theta[list(seq)].unsqueeze(-1)
        (g,) = torch.autograd.grad(
            double_sample_loss(theta[0].expand(n_draws), q_next, r, gamma, groups, 1), theta
        )
        q_next = theta[list(seq)].unsqueeze(-1)
        loss = _independent_pairs_loss(theta[0].expand(n_draws), q_next, r, gamma, n_draws)
        (h,) = torch.autograd.grad(loss / n_draws, theta)
        e_ds, e_jk = e_ds + w * g, e_jk + w * h
    mean_delta = theta[0] - gamma * (p * theta[1] + (1 - p) * theta[2])
    (true,) = torch.autograd.grad(mean_delta.square(), theta)
    return e_ds, e_jk, true


def test_rg_ds_is_rg_on_the_drawn_model_and_baird_pairs_are_unbiased_but_unbounded() -> None:
    """Over fresh draws, Baird's independent pairs (j != k) give the true MSBE gradient exactly
    and rg_ds (j = k included) does not, by a bias that falls as 1 / n; but on one fixed set
    of draws Baird's objective has no minimum (spreading V(1) from V(2) lowers it without end),
    which is why full-batch rg_ds keeps the j = k pairs (training/gradients.py)."""
    bias = {}
    for n_draws in (2, 3, 5):
        e_ds, e_jk, true = _expected_gradients(n_draws, p=0.3)
        torch.testing.assert_close(e_jk, true, rtol=1e-12, atol=1e-12)
        bias[n_draws] = float((e_ds - true).abs().max())
        assert bias[n_draws] > 1e-3, (n_draws, e_ds, true)
    assert bias[5] < bias[3] < bias[2]
    draws = torch.tensor([1, 2, 1, 2])  # one fixed dataset: both next states drawn
    r = torch.zeros(4, dtype=torch.float64)
    objective = []
    for spread in (0.0, 10.0, 100.0):
        theta = torch.tensor([0.0, spread, -spread], dtype=torch.float64)
        q_next = theta[draws].unsqueeze(-1)
        objective.append(float(_independent_pairs_loss(theta[0].expand(4), q_next, r, 0.9, 4)))
    assert objective[0] == 0.0 and objective[2] < objective[1] < -1.0  # no lower bound
