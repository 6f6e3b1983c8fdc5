"""model=linear on Baird's star: stacked = alone, TD's expected update diverges, RG converges."""

from __future__ import annotations

from dataclasses import replace

import torch

from tdrg.config import (
    Config,
    EnvConfig,
    EvalConfig,
    MethodConfig,
    ModelConfig,
    TrainConfig,
    validate,
)
from tdrg.data.baird_dataset import baird_dataset
from tdrg.envs.baird import Baird, classic_features
from tdrg.evaluation.weights import weight_norm
from tdrg.training import api
from tdrg.training.linear import StackedLinear, build_linear_q, is_linear


def baird_cfg(
    method: str, steps: int = 600, trials: int = 1, dtype: str = "float32", **method_kw
) -> Config:
    return validate(
        Config(
            env=EnvConfig(name="baird", gamma=0.99, encoding="features"),
            method=MethodConfig(name=method, **method_kw),
            model=ModelConfig(name="linear"),
            train=TrainConfig(
                steps=steps,
                lr=0.1,
                lr_decay=1.0,
                lr_decay_every=100,
                optimizer="sgd",
                log_every=50,
                progress=False,
                max_loss_ratio=0,
                dtype=dtype,
            ),
            eval=EvalConfig(every=0),
            gamma=0.99,
            trials=trials,
        )
    )


def trained(cfg: Config) -> tuple[list[torch.nn.Module], list[float], list[float]]:
    """The trained nets of `cfg` on the star, their initial weight norms, their final losses."""
    got: list = []

    def keep(learner) -> None:
        got.extend(learner.nets)
        got.append([weight_norm(n) for n in learner.nets])

    h = api.train_config(cfg, Baird(), transitions=baird_dataset(), on_learner=keep)
    *nets, before = got
    return nets, before, h.finals  # the learner copies trained members back into its nets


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
