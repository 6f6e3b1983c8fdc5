"""Each method's update direction against an explicit formula, in float64 on a tiny net."""

from __future__ import annotations

import pytest
import torch

from tdrg.training.gradients import bellman_loss, method_weights
from tdrg.training.qnet import mlp

GAMMA = 0.9
N, D, A = 7, 3, 2


@pytest.fixture
def problem() -> tuple[torch.nn.Module, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    net = mlp(D, [5, 4], A).double()
    s = torch.randn(N, D, generator=g, dtype=torch.float64)
    sp = torch.randn(N, D, generator=g, dtype=torch.float64)
    a = torch.randint(0, A, (N,), generator=g)
    r = torch.randn(N, generator=g, dtype=torch.float64)
    return net, s, a, sp, r


def grad_of(net: torch.nn.Module, scalar: torch.Tensor) -> torch.Tensor:
    gs = torch.autograd.grad(scalar, list(net.parameters()))
    return torch.cat([g.reshape(-1) for g in gs])


def method_grad(net, s, a, sp, r, name, phi=0.5, mask=None) -> torch.Tensor:
    q_sa = net(s)[torch.arange(N), a]
    loss = bellman_loss(q_sa, net(sp), r, GAMMA, method_weights(name, phi), mask)
    return grad_of(net, loss)


def explicit(net, s, a, sp, r, w_p: float, w_b: float, mask=None) -> torch.Tensor:
    """2/N sum_i delta_i (w_p dQ(s_i,a_i) - w_b gamma m_i dQ(s'_i, a*_i)), one at a time.

    delta_i = Q(s_i,a_i) - r_i - gamma m_i max Q(s'_i,.); m_i = 1 unless `mask` says 0.
    """
    total = 0.0
    for i in range(N):
        m = 1.0 if mask is None else float(mask[i])
        q_next = net(sp[i : i + 1])[0]
        a_star = int(torch.argmax(q_next))
        q = net(s[i : i + 1])[0, a[i]]
        delta = (q - r[i] - GAMMA * m * q_next[a_star]).detach()
        dq = grad_of(net, q)
        dq_next = grad_of(net, net(sp[i : i + 1])[0, a_star])
        total = total + delta * (w_p * dq - w_b * GAMMA * m * dq_next)
    return 2.0 / N * total


def test_rg_is_the_true_gradient_of_the_loss(problem) -> None:
    net, s, a, sp, r = problem
    q_sa = net(s)[torch.arange(N), a]
    plain = (q_sa - r - GAMMA * net(sp).max(dim=1).values).square().mean()
    torch.testing.assert_close(method_grad(*problem, "rg"), grad_of(net, plain), rtol=1e-12, atol=0)
    torch.testing.assert_close(
        method_grad(*problem, "rg"), explicit(*problem, 1, 1), rtol=1e-10, atol=1e-14
    )


def test_td_is_the_semi_gradient(problem) -> None:
    torch.testing.assert_close(
        method_grad(*problem, "td"), explicit(*problem, 1, 0), rtol=1e-10, atol=1e-14
    )


def test_bsg_is_rg_minus_td(problem) -> None:
    bsg = method_grad(*problem, "bsg")
    torch.testing.assert_close(bsg, explicit(*problem, 0, 1), rtol=1e-10, atol=1e-14)
    torch.testing.assert_close(
        bsg, method_grad(*problem, "rg") - method_grad(*problem, "td"), rtol=1e-10, atol=1e-14
    )


def test_residual_spans_td_to_rg(problem) -> None:
    td, rg = method_grad(*problem, "td"), method_grad(*problem, "rg")
    torch.testing.assert_close(method_grad(*problem, "residual", phi=0.0), td, rtol=1e-12, atol=0)
    torch.testing.assert_close(method_grad(*problem, "residual", phi=1.0), rg, rtol=1e-12, atol=0)
    torch.testing.assert_close(
        method_grad(*problem, "residual", phi=0.3), td + 0.3 * (rg - td), rtol=1e-10, atol=1e-14
    )


def test_loss_value_is_the_bellman_residual_for_every_method(problem) -> None:
    net, s, a, sp, r = problem
    q_sa = net(s)[torch.arange(N), a]
    expected = ((q_sa - r - GAMMA * net(sp).max(dim=1).values) ** 2).mean()
    for name in ("td", "rg", "bsg", "residual"):
        got = bellman_loss(q_sa, net(sp), r, GAMMA, method_weights(name, 0.4))
        assert got.item() == pytest.approx(expected.item(), rel=1e-15)


def test_mask_drops_the_bootstrap_at_terminal_next_states(problem) -> None:
    net, s, a, sp, r = problem
    mask = torch.ones(N, dtype=torch.float64)
    mask[[1, 4]] = 0.0
    q_sa = net(s)[torch.arange(N), a]
    v = net(sp).max(dim=1).values
    expected = ((q_sa - r - GAMMA * v * mask) ** 2).mean()
    got = bellman_loss(q_sa, net(sp), r, GAMMA, method_weights("rg"), mask)
    assert got.item() == pytest.approx(expected.item(), rel=1e-15)
    unmasked = bellman_loss(q_sa, net(sp), r, GAMMA, method_weights("rg"))
    assert got.item() != pytest.approx(unmasked.item(), rel=1e-6)


@pytest.mark.parametrize(
    ("name", "w_p", "w_b"), [("td", 1, 0), ("rg", 1, 1), ("bsg", 0, 1), ("residual", 1, 0.3)]
)
def test_mask_gradient_matches_the_explicit_formula(problem, name, w_p, w_b) -> None:
    """At a masked (terminal) s' the target is r alone: no bootstrap value, no gradient to s'."""
    net, s, a, sp, r = problem
    mask = torch.ones(N, dtype=torch.float64)
    mask[[1, 4]] = 0.0
    got = method_grad(*problem, name, phi=0.3, mask=mask)
    torch.testing.assert_close(got, explicit(*problem, w_p, w_b, mask=mask), rtol=1e-10, atol=1e-14)
    assert not torch.allclose(got, method_grad(*problem, name, phi=0.3), rtol=1e-6, atol=0)
    if name == "rg":  # masked RG is the true gradient of the masked loss
        q_sa = net(s)[torch.arange(N), a]
        plain = (q_sa - r - GAMMA * net(sp).max(dim=1).values * mask).square().mean()
        torch.testing.assert_close(got, grad_of(net, plain), rtol=1e-12, atol=0)


def test_leading_axes_are_kept_for_ensembles() -> None:
    q_sa = torch.zeros(3, 5)
    q_next = torch.ones(3, 5, 2)
    loss = bellman_loss(q_sa, q_next, torch.zeros(5), 0.5, method_weights("td"))
    assert loss.shape == (3,)
    torch.testing.assert_close(loss, torch.full((3,), 0.25))


def test_unknown_method_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown method 'sarsa'"):
        method_weights("sarsa")
