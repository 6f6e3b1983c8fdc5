"""model=linear on Baird's star: stacked = alone, TD's expected update diverges, RG converges."""

from __future__ import annotations

from dataclasses import replace

import torch

from tdrg.config import (
    ModelConfig,
    validate,
)
from tdrg.envs.baird import classic_features
from tdrg.evaluation.weights import weight_norm
from tdrg.training.linear import StackedLinear, build_linear_q, is_linear
from tests.training.helpers import baird_cfg, trained


def test_linear_q_is_phi_times_w() -> None:
    net = build_linear_q(8, 2, seed=3, dtype=torch.float64)
    assert is_linear(net) and sum(p.numel() for p in net.parameters()) == 16
    x = torch.as_tensor(classic_features(), dtype=torch.float64)
    torch.testing.assert_close(net(x), x @ net[0].weight.T, rtol=0, atol=0)
    assert torch.equal(build_linear_q(8, 2, 3, torch.float64)[0].weight, net[0].weight)


def test_stacked_linear_gives_each_member_its_own_numbers() -> None:
    nets = [build_linear_q(8, 2, seed=s, dtype=torch.float64) for s in range(3)]
    stack = StackedLinear.from_members(nets)
    x = torch.as_tensor(classic_features(), dtype=torch.float64)
    q = stack(x)
    for k, n in enumerate(nets):
        torch.testing.assert_close(q[k], n(x))
        assert torch.equal(stack.member(k)[0].weight, n[0].weight)


def test_td_weights_grow_and_rg_stays_bounded_on_the_star() -> None:
    (td,), (td0,), (td_loss,) = trained(baird_cfg("td"))
    (rg,), (rg0,), (rg_loss,) = trained(baird_cfg("rg"))
    assert weight_norm(td) > 10 * td0  # semi-gradient TD: off the ball, growing
    assert weight_norm(rg) <= rg0 * (1 + 1e-9)  # GD on a convex quadratic at a stable step
    assert rg_loss < 1e-3 < td_loss


def test_stacked_trials_train_as_alone() -> None:
    """In float64: over 200 diverging TD steps float32 promises no tolerance across kernels
    (docs/reliability.md, "Determinism")."""
    nets, _, _ = trained(baird_cfg("td", steps=200, trials=3, dtype="float64"))
    for k in range(3):
        (alone,), _, _ = trained(replace(baird_cfg("td", steps=200, dtype="float64"), seed=k))
        torch.testing.assert_close(alone[0].weight, nets[k][0].weight, rtol=1e-9, atol=0)


def test_the_books_setting_reproduces_its_semi_gradient_dp_on_the_star() -> None:
    """model.init=book with SGD at lr 0.035 is Sutton & Barto's Figure 11.2 (semi-gradient DP,
    w0 = (1, 1, 1, 1, 1, 1, 10, 1), alpha = 0.01, gamma = 0.99): the solid action's weights
    follow the book's expected update, w += alpha / 7 * sum_s (gamma v(7) - v(s)) phi(s), run
    here as an independent numpy recursion. lr = 3.5 alpha: the loss is the mean squared TD
    error over the dataset's 49 equal-weight rows, 7 of them solid (one per state), so its
    gradient on the solid weights is 2 lr / 49 * sum_s delta phi(s) = alpha / 7 * sum_s ..."""
    import numpy as np

    cfg = baird_cfg("td", steps=1000, dtype="float64")
    cfg = validate(
        replace(cfg, model=ModelConfig("linear", "book"), train=replace(cfg.train, lr=0.035))
    )
    (net,), _, _ = trained(cfg)
    phi = classic_features().astype(np.float64)
    w = np.array([1, 1, 1, 1, 1, 1, 10, 1.0])
    for _ in range(1000):
        v = phi @ w
        w = w + 0.01 / 7 * ((0.99 * v[6] - v) @ phi)
    solid = net[0].weight.detach().numpy()[1]
    np.testing.assert_allclose(solid, w, rtol=1e-5)  # the weights come back in float32
    np.testing.assert_allclose(solid[[0, 6, 7]], [114.4337, 6.85, 335.0012], atol=2e-3)
    assert np.abs(solid).max() > 300  # diverging: 1.0068x a step


def test_the_books_init_is_refused_off_bairds_star() -> None:
    import pytest

    from tdrg.config import ConfigError

    cfg = baird_cfg("td")
    with pytest.raises(ConfigError, match="model.init=book is Baird's book setting"):
        validate(replace(cfg, model=ModelConfig("mlp", "book")))
