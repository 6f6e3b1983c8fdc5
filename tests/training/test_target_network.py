"""method.target_period: 0 is today's TD to the bit; C > 0 bootstraps from a copy refreshed every
C steps, on TD and on the residual family (targets on both sides)."""

from __future__ import annotations

import copy

import pytest
import torch

from tdrg.config import Config, EnvConfig, EvalConfig, MethodConfig, TrainConfig, validate
from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.transitions import distinct
from tdrg.envs.gridworld import GridWorld
from tdrg.training import api
from tdrg.training.qnet import build_qnet

STEPS = 40


def grid_cfg(method: str = "td", period: int = 0, steps: int = STEPS, **train) -> Config:
    return validate(
        Config(
            env=EnvConfig(name="gridworld", gamma=0.95),
            method=MethodConfig(name=method, target_period=period),
            train=TrainConfig(
                **{
                    "steps": steps,
                    "lr": 1e-3,
                    "lr_decay": 0.5,
                    "lr_decay_every": 15,
                    "hidden": [16, 16],
                    "log_every": 10,
                    "progress": False,
                    **train,
                }
            ),
            eval=EvalConfig(every=0),
            gamma=0.95,
        )
    )


def trained_net(cfg: Config) -> torch.nn.Module:
    got = []
    api.train_config(
        cfg,
        GridWorld(),
        transitions=grid_dataset(GridWorld()),
        on_learner=lambda le: got.append(le),
    )
    return got[0].nets[0]


def todays_td(cfg: Config) -> torch.nn.Module:
    """TD as the paper's code has it, written out: one pass over the distinct states, the
    bootstrap max under stop-gradient, fused Adam and the step decay."""
    env = GridWorld()
    d = distinct(grid_dataset(env))
    net = build_qnet(env.feature_dim, cfg.train.hidden, env.n_actions, cfg.seed, torch.float32)
    x = torch.as_tensor(env.features(d.states), dtype=torch.float32)
    s_idx, nxt = torch.as_tensor(d.s_idx), torch.as_tensor(d.next_idx)
    a, r = torch.as_tensor(d.actions), torch.as_tensor(d.rewards, dtype=torch.float32)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.train.lr, fused=True)
    sched = torch.optim.lr_scheduler.StepLR(
        opt, step_size=cfg.train.lr_decay_every, gamma=cfg.train.lr_decay
    )
    for _ in range(cfg.train.steps):
        q = net(x)
        delta = q[s_idx, a] - r - cfg.gamma * q[nxt].max(dim=-1).values.detach()
        opt.zero_grad(set_to_none=True)
        delta.square().mean().backward()
        opt.step()
        sched.step()
    return net


def params(net: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in net.parameters()]


def test_period_zero_is_todays_td_to_the_bit() -> None:
    cfg = grid_cfg("td", 0)
    for got, want in zip(params(trained_net(cfg)), params(todays_td(cfg)), strict=True):
        assert torch.equal(got, want)


def test_period_one_is_the_plain_method() -> None:
    """A target refreshed every step is the net itself: TD to the bit, RG up to rounding."""
    for got, want in zip(
        params(trained_net(grid_cfg("td", 1))), params(trained_net(grid_cfg("td", 0))), strict=True
    ):
        assert torch.equal(got, want)
    rg1, rg0 = (trained_net(grid_cfg("rg", c, dtype="float64")) for c in (1, 0))  # float64:
    for got, want in zip(params(rg1), params(rg0), strict=True):  # RG's steps amplify rounding
        torch.testing.assert_close(got, want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("method", ["td", "rg", "residual"])
def test_target_is_the_net_of_the_last_refresh(method: str) -> None:
    cfg = grid_cfg(method, period=5)
    env = GridWorld()
    data = grid_dataset(env)
    learner = api.make_learner(cfg, env, api.build_nets(cfg, env, [0]), transitions=data)
    at_refresh = None
    for step in range(8):
        if step == 5:
            at_refresh = copy.deepcopy(learner.model.state_dict())
        losses = learner.losses(step)
        learner.update(losses.sum())
    assert at_refresh is not None and learner.target is not None
    for k, v in learner.target.state_dict().items():
        assert torch.equal(v, at_refresh[k])
        assert not torch.equal(v, learner.model.state_dict()[k])  # the net moved on since
    # the checkpoint carries the target: a restored learner has the same one
    other = api.make_learner(cfg, env, api.build_nets(cfg, env, [0]), transitions=data)
    other.load_state_dict(copy.deepcopy(learner.state_dict()))
    for k, v in other.target.state_dict().items():
        assert torch.equal(v, at_refresh[k])


def test_a_slow_target_changes_the_run_and_logs_the_true_residual() -> None:
    slow, plain = trained_net(grid_cfg("td", 1000)), trained_net(grid_cfg("td", 0))
    assert any(not torch.equal(a, b) for a, b in zip(params(slow), params(plain), strict=True))
    cfg = grid_cfg("td", 1000)
    env = GridWorld()
    learner = api.make_learner(
        cfg, env, api.build_nets(cfg, env, [0]), transitions=grid_dataset(env)
    )
    for step in range(5):
        learner.update(learner.losses(step).sum())
    plain_loss = learner.problem.loss(learner.model, learner.weights)  # no target: the residual
    torch.testing.assert_close(learner.losses(5), plain_loss.reshape(1))


def test_negative_period_is_refused() -> None:
    from tdrg.config import ConfigError

    with pytest.raises(ConfigError, match="target_period must be non-negative"):
        grid_cfg("td", -1)
