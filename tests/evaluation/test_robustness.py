"""Parameter noise: α = 0 is exact, TD and RG nets get the same noise, one direction per draw
at every α, α = 1 collapses."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch
from torch import nn

from tdrg.envs.gridworld import GridWorld, value_iteration
from tdrg.evaluation.regimes import grid_truth
from tdrg.evaluation.robustness import (
    DEFAULT_ALPHAS,
    noise_seed,
    perturbation_curve,
    perturbed,
)
from tdrg.evaluation.rollout import greedy_actions
from tdrg.training.qnet import build_qnet, fingerprint
from tests.helpers import greedy_return, summarise

GAMMA = 0.95


@pytest.fixture(scope="module")
def world() -> GridWorld:
    return GridWorld()


@pytest.fixture(scope="module")
def fitted(world: GridWorld) -> nn.Module:
    """A small MLP regressed onto Q*: it acts optimally (return 0.95 from the start)."""
    v, _ = value_iteration(world, GAMMA)
    q = world.reward_table + GAMMA * v[world.next_state_table]
    q[world.terminal_mask] = 0.0
    net = build_qnet(world.feature_dim, [32, 32], 4, seed=0, dtype=torch.float64)
    x = torch.as_tensor(world.features(world.as_states(np.arange(15))), dtype=torch.float64)
    y = torch.as_tensor(q)
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    for _ in range(200):
        loss = ((net(x) - y) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    cells = world.as_states(np.arange(world.n_states))
    greedy = greedy_actions(net, world, cells)
    assert grid_truth(world, GAMMA, v, greedy)["policy_agreement"] == 1.0
    return net


def grid_score(world: GridWorld):
    starts = world.eval_starts(1, 0)
    return lambda net: greedy_return(net, world, starts)


def test_default_alphas() -> None:
    a = np.asarray(DEFAULT_ALPHAS)
    assert a[0] == 0.0 and a[1] == 1e-4 and a[-1] == 1.0
    assert np.all(np.diff(a) > 0)
    assert np.sum((a >= 3e-3) & (a <= 3e-2)) >= 3  # fine where Grid World policies break


def test_alpha_zero_is_the_unperturbed_score_and_net_is_untouched(
    world: GridWorld, fitted: nn.Module
) -> None:
    score = grid_score(world)
    before = fingerprint(fitted)
    base = score(fitted)
    assert base == pytest.approx(0.95, abs=1e-12)
    df = perturbation_curve(fitted, [0.0, 1e-2, 1.0], draws=3, seed=1, score=score)
    assert list(df.columns) == ["alpha", "draw", "reward"] and len(df) == 9
    assert (df[df.alpha == 0.0].reward == base).all()
    assert fingerprint(fitted) == before


def test_largest_alpha_collapses_the_reward(world: GridWorld, fitted: nn.Module) -> None:
    df = perturbation_curve(fitted, DEFAULT_ALPHAS, draws=4, seed=2, score=grid_score(world))
    s = summarise(df).set_index("alpha")
    assert s.loc[1e-4, "mean"] == pytest.approx(0.95, abs=1e-12)  # no visible effect
    assert s.loc[1.0, "mean"] < 0.0  # collapsed: a trap or the time limit, never the goal


def noise_of(net: nn.Module, alpha: float, seed: int) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    out = perturbed(net, alpha, g)
    return [(q - p).detach() for p, q in zip(net.parameters(), out.parameters(), strict=True)]


def test_equal_shapes_get_equal_noise() -> None:
    """The TD and RG nets of a trial: same shapes, different parameters, the same noise."""
    a = build_qnet(15, [8, 8], 4, seed=1, dtype=torch.float64)
    b = build_qnet(15, [8, 8], 4, seed=2, dtype=torch.float64)
    assert fingerprint(a) != fingerprint(b)
    recorded: dict[str, list[list[torch.Tensor]]] = {"a": [], "b": []}

    def recorder(key: str, original: nn.Module):
        def score(net: nn.Module) -> float:
            pairs = zip(original.parameters(), net.parameters(), strict=True)
            recorded[key].append([q.detach() - p.detach() for p, q in pairs])
            return 0.0

        return score

    for key, net in (("a", a), ("b", b)):
        perturbation_curve(net, [0.0, 0.1, 1.0], draws=2, seed=7, score=recorder(key, net))
    assert len(recorded["a"]) == len(recorded["b"]) == 5  # α = 0 is scored once
    for da, db in zip(recorded["a"], recorded["b"], strict=True):
        for x, y in zip(da, db, strict=True):
            torch.testing.assert_close(x, y, rtol=0, atol=1e-14)
    # α = 0 adds none; draws differ in direction; a draw keeps its direction at every α
    assert all((t == 0).all() for t in recorded["a"][0])
    assert not torch.allclose(recorded["a"][1][0], recorded["a"][2][0])
    for small, large in ((1, 3), (2, 4)):
        for x, y in zip(recorded["a"][small], recorded["a"][large], strict=True):
            torch.testing.assert_close(x * 10, y, rtol=1e-9, atol=1e-12)


def test_noise_independent_of_dtype() -> None:
    net = build_qnet(4, [8], 2, seed=3, dtype=torch.float64)
    n64 = noise_of(net, 1.0, noise_seed(0, 1))
    n32 = noise_of(build_qnet(4, [8], 2, seed=3, dtype=torch.float32), 1.0, noise_seed(0, 1))
    for x, y in zip(n64, n32, strict=True):
        torch.testing.assert_close(x.float(), y, rtol=0, atol=1e-5)
    assert noise_seed(0, 1) != noise_seed(1, 0) and noise_seed(0, 1) == noise_seed(0, 1)


def test_summarise() -> None:
    df = pd.DataFrame(
        {"alpha": [0.0, 0.0, 0.1, 0.1, 0.1], "draw": [0, 1, 0, 1, 2], "reward": [1, 1, 0, 2, 4.0]}
    )
    s = summarise(df)
    assert list(s.columns) == ["alpha", "mean", "std", "min", "max"]
    assert s.alpha.tolist() == [0.0, 0.1]
    assert s["mean"].tolist() == [1.0, 2.0]
    assert s["std"].tolist() == [0.0, 2.0]
    assert s["min"].tolist() == [1.0, 0.0] and s["max"].tolist() == [1.0, 4.0]
