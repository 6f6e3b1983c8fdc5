"""Gradient-TD (TDC, GTD2) and expected emphatic TD on Baird's star: tdrg's runs against an
independent numpy recursion, and the behaviour of Sutton & Barto's Figures 11.5 and 11.6."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from tdrg.config import ConfigError, ModelConfig, validate
from tdrg.data.baird_dataset import baird_dataset
from tdrg.data.transitions import distinct
from tdrg.envs.baird import Baird, classic_features
from tdrg.evaluation.pbe import ProjectedBellmanError
from tdrg.training import api
from tdrg.training.emphatic import row_emphasis
from tdrg.training.gradients import gradient_td_loss
from tdrg.training.linear import BOOK_W0
from tests.training.helpers import baird_cfg, trained

GAMMA = 0.99
BOOK_LR = {"td": 0.035, "tdc": 0.0175, "gtd2": 0.0175, "etd": 0.105}
"""The book's α (0.01 for TD, Fig. 11.2; 0.005 for TDC, Fig. 11.5; 0.03 for ETD, Fig. 11.6) as
lr = 3.5·α: 2·lr/49 per row is α/7 per state (tests/training/test_linear.py)."""


def book_cfg(method: str, steps: int = 1000):
    cfg = baird_cfg(method, steps=steps, dtype="float64")
    return validate(
        replace(
            cfg, model=ModelConfig("linear", "book"), train=replace(cfg.train, lr=BOOK_LR[method])
        )
    )


def star() -> tuple[np.ndarray, np.ndarray, list[tuple[int, int, int]]]:
    """The star written out by hand: (φ(s, a) of each row (49, 16), φ(s', solid), the rows)."""
    x = np.zeros((7, 8))
    for i in range(6):
        x[i, i], x[i, 7] = 2.0, 1.0
    x[6, 6], x[6, 7] = 1.0, 2.0
    rows = [(s, 0, k) for s in range(7) for k in range(6)] + [(s, 1, 6) for s in range(7)]

    def phi(s: int, a: int) -> np.ndarray:
        v = np.zeros(16)
        v[8 * a : 8 * a + 8] = x[s]
        return v

    return (
        np.array([phi(s, a) for s, a, _ in rows]),
        np.array([phi(n, 1) for _, _, n in rows]),
        rows,
    )


def followon(rows: list[tuple[int, int, int]]) -> np.ndarray:
    """Each row's emphasis f / d by iterating f <- d + γ P_πᵀ f (not a linear solve)."""
    pairs = sorted({(s, a) for s, a, _ in rows})
    at = {p: i for i, p in enumerate(pairs)}
    d = np.zeros(len(pairs))
    for s, a, _ in rows:
        d[at[s, a]] += 1 / len(rows)
    f = d.copy()
    for _ in range(20000):
        nxt = d.copy()
        for s, a, n in rows:  # each row carries its pair's followon on, share 1/count
            nxt[at[n, 1]] += GAMMA * f[at[s, a]] / (d[at[s, a]] * len(rows))
        f = nxt
    return np.array([f[at[s, a]] / d[at[s, a]] for s, a, _ in rows])


def recursion(method: str, steps: int) -> np.ndarray:
    """θ = (dashed block, solid block) after `steps` expected updates from the book's w0."""
    p, pn, rows = star()
    th, w = np.tile(np.array(BOOK_W0), 2), np.zeros(16)
    lr, m = BOOK_LR[method], followon(rows) if method == "etd" else np.ones(len(rows))
    for _ in range(steps):
        delta = GAMMA * pn @ th - p @ th
        u = p @ w
        if method in ("td", "etd"):
            step = (m * delta) @ p
        elif method == "tdc":
            step = delta @ p - GAMMA * u @ pn
        else:
            step = u @ (p - GAMMA * pn)
        if method in ("tdc", "gtd2"):
            w = w + 2 * lr * 10.0 * ((delta - u) @ p) / len(rows)
        th = th + 2 * lr * step / len(rows)
    return th


@pytest.mark.parametrize("method", ["tdc", "gtd2", "etd"])
def test_tdrgs_expected_updates_follow_an_independent_recursion(method: str) -> None:
    (net,), _, _ = trained(book_cfg(method))
    got = net[0].weight.detach().double().numpy().reshape(-1)  # (dashed, solid) blocks
    np.testing.assert_allclose(got, recursion(method, 1000), rtol=1e-5, atol=1e-6)  # float32


def measured(method: str, steps: int = 1000) -> tuple[float, float, float, float]:
    """(√PBE, √VE) at the start and after `steps` of the book's setting."""
    zero = np.zeros((7, 2))
    pbe = ProjectedBellmanError(Baird(), baird_dataset(), GAMMA, "bootstrap", zero)
    (net,), _, _ = trained(book_cfg(method, steps))

    def ve(w: np.ndarray) -> float:
        return float(np.sqrt(np.mean((classic_features() @ w.T) ** 2)))

    start = api.build_nets(book_cfg(method), Baird(), [0])[0]
    return (
        pbe.root_pbe(start),
        ve(start[0].weight.detach().numpy()),
        pbe.root_pbe(net),
        ve(net[0].weight.detach().numpy()),
    )


def test_expected_tdc_drives_the_pbe_to_zero_while_the_value_error_stays_as_in_figure_11_5() -> (
    None
):
    """The book: 'the PBE falls to zero ... After 1000 iterations we are still far from an
    optimal solution, as we can see from the VE, which remains almost 2.'"""
    pbe0, ve0, pbe, ve = measured("tdc")
    assert pbe < 1e-3 * pbe0
    assert 1.5 < ve < 2.5 and ve > 0.3 * ve0
    pbe0_td, _, pbe_td, _ = measured("td")
    assert pbe_td > 5 * pbe0_td  # semi-gradient TD from the same start: the PBE grows


def test_expected_emphatic_td_converges_as_in_figure_11_6() -> None:
    _, ve0, pbe, ve = measured("etd")
    assert ve < 1e-4 * ve0 and pbe < 1e-4  # at float32's floor (the run's dtype)


def test_bairds_emphasis_is_its_followon_in_closed_form() -> None:
    """Dashed pairs are never the target's, so their followon is their share (M = 1); an
    outer solid pair takes γ/7 from the dashed rows (M = 1 + 7γ); the seventh's solid pair
    takes every solid pair's (M = (1 + 6γ + 42γ²) / (1 − γ))."""
    data = distinct(baird_dataset())
    m = row_emphasis(data, Baird().target_policy(data.states), GAMMA, None)
    pairs = {(int(s), int(a)): v for s, a, v in zip(data.s_idx, data.actions, m, strict=True)}
    g = GAMMA
    for s in range(7):
        assert pairs[s, 0] == pytest.approx(1.0)
    for s in range(6):
        assert pairs[s, 1] == pytest.approx(1 + 7 * g)
    assert pairs[6, 1] == pytest.approx((1 + 6 * g + 42 * g * g) / (1 - g))
    np.testing.assert_allclose(np.sort(m), np.sort(followon(star()[2])), rtol=1e-9)


@pytest.mark.parametrize("method", ["tdc", "gtd2"])
def test_the_surrogates_gradient_is_the_update_and_its_value_the_residual(method: str) -> None:
    gen = torch.Generator().manual_seed(0)
    q, qn, u, r = (torch.randn(12, generator=gen, dtype=torch.float64) for _ in range(4))
    q, qn, u = (t.clone().requires_grad_(True) for t in (q, qn, u))
    loss = gradient_td_loss(q, qn.unsqueeze(-1), u, r, 0.9, method, 3.0)
    loss.backward()
    n, delta = 12, (r + 0.9 * qn - q).detach()  # the book's δ
    if method == "tdc":
        want_q, want_qn = -2 * delta / n, 2 * 0.9 * u.detach() / n
    else:
        want_q, want_qn = -2 * u.detach() / n, 2 * 0.9 * u.detach() / n
    torch.testing.assert_close(q.grad, want_q)  # descent: θ += 2·lr·E[...]
    torch.testing.assert_close(qn.grad, want_qn)
    torch.testing.assert_close(u.grad, 2 * 3.0 * (u.detach() - delta) / n)
    torch.testing.assert_close(loss.detach(), delta.square().mean())


def test_tdc_without_its_correction_is_td() -> None:
    gen = torch.Generator().manual_seed(1)
    q, qn, r = (torch.randn(9, generator=gen, dtype=torch.float64) for _ in range(3))
    q = q.requires_grad_(True)
    gradient_td_loss(q, qn.unsqueeze(-1), torch.zeros(9), r, 0.9, "tdc", 10.0).backward()
    g_tdc = q.grad.clone()
    q.grad = None
    (q - r - 0.9 * qn).square().mean().backward()
    torch.testing.assert_close(g_tdc, q.grad)


def test_the_pbe_is_the_bellman_error_projected_on_the_features() -> None:
    """Against Π = Φ (Φᵀ D Φ)⁺ Φᵀ D over the 14 (s, a) pairs, D their share of the rows."""
    p, pn, rows = star()
    pairs = sorted({(s, a) for s, a, _ in rows})
    at = {q: i for i, q in enumerate(pairs)}
    big = np.array([p[[i for i, r in enumerate(rows) if r[:2] == q][0]] for q in pairs])
    d = np.zeros(14)
    for s, a, _ in rows:
        d[at[s, a]] += 1 / 49
    net = api.build_nets(baird_cfg("td"), Baird(), [5], torch.float64)[0]
    th = net[0].weight.detach().numpy().reshape(-1)
    db = np.zeros(14)  # the expected TD error of each pair
    for (s, a, _), pi, pni in zip(rows, p, pn, strict=True):
        db[at[s, a]] += (GAMMA * pni @ th - pi @ th) / (49 * d[at[s, a]])
    dd = np.diag(d)
    proj = big @ np.linalg.pinv(big.T @ dd @ big) @ big.T @ dd @ db
    pbe = ProjectedBellmanError(Baird(), baird_dataset(), GAMMA, "bootstrap", np.zeros((7, 2)))
    assert pbe.root_pbe(net) == pytest.approx(np.sqrt(proj @ dd @ proj), rel=1e-9)


def _steps(learner, start: int, n: int) -> None:
    for step in range(start, start + n):
        learner.update(learner.losses(step).sum())


@pytest.mark.parametrize("method", ["tdc", "etd"])
def test_a_resumed_learner_continues_as_one_that_never_stopped(method: str) -> None:
    """The secondary head is part of the learner's state: 150 + 150 steps equal 300."""
    cfg = book_cfg(method, steps=300)
    data = baird_dataset()

    def learner():
        nets = api.build_nets(cfg, Baird(), [0], torch.float64)
        return api.make_learner(cfg, Baird(), nets, dtype=torch.float64, transitions=data)

    straight, first = learner(), learner()
    _steps(straight, 0, 300)
    _steps(first, 0, 150)
    second = learner()
    second.load_state_dict(first.state_dict())
    _steps(second, 150, 150)
    torch.testing.assert_close(second.models()[0][0].weight, straight.models()[0][0].weight)
    if method == "tdc":
        assert straight.aux is not None and float(straight.aux[0].weight.detach().abs().sum()) > 0


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"model": ModelConfig("mlp")}, "method=tdc is the expected update of a linear Q"),
        ({"method": "etd", "env": "gridworld"}, "method=etd weights rows by the followon"),
    ],
)
def test_these_methods_are_refused_where_they_are_not_defined(change: dict, match: str) -> None:
    from tdrg.config import EnvConfig, MethodConfig

    cfg = baird_cfg("td")
    method = MethodConfig(name=change.get("method", "tdc"))
    cfg = replace(cfg, method=method, model=change.get("model", cfg.model))
    if "env" in change:
        cfg = replace(cfg, env=EnvConfig(name="gridworld", encoding="features"))
    with pytest.raises(ConfigError, match=match):
        validate(cfg)
