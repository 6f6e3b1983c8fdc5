"""Online DQN (replay, no target network): behaviour, time limits, masking, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from torch import nn

from tdrg.config import SettingConfig, TrainConfig
from tdrg.envs.classic import CartPole
from tdrg.envs.gridworld import GridWorld
from tdrg.training.gradients import method_weights
from tdrg.training.loop import DivergedError
from tdrg.training.online import (
    EpsilonGreedy,
    buffer_loss,
    replay_loss,
)
from tdrg.training.qnet import build_qnet
from tests.training.helpers import OnlineResult, train_online

CPU = torch.device("cpu")


def train_cfg(**kw) -> TrainConfig:
    base = dict(steps=200, lr=1e-3, lr_decay=0.5, lr_decay_every=100, log_every=50, progress=False)
    return TrainConfig(**{**base, **kw})


def setting_cfg(**kw) -> SettingConfig:
    base = dict(name="online", batch_size=16, buffer_size=1000, warmup=50, max_episode_steps=30)
    return SettingConfig(**{**base, **kw})


def run(
    env=None,
    method: str = "td",
    terminal: str = "bootstrap",
    seed: int = 0,
    train: TrainConfig | None = None,
    setting: SettingConfig | None = None,
    **kw,
) -> tuple[OnlineResult, nn.Module]:
    env = env or GridWorld()
    torch.set_num_threads(1)
    net = build_qnet(env.feature_dim, [16, 16], env.n_actions, seed=1, dtype=torch.float32)
    gamma = env.default_gamma
    res = train_online(
        net,
        env,
        method_weights(method),
        gamma,
        terminal,
        train or train_cfg(),
        setting or setting_cfg(),
        seed,
        CPU,
        **kw,
    )
    return res, net


def test_epsilon_greedy_action_frequencies() -> None:
    net = nn.Linear(15, 4)
    with torch.no_grad():
        net.weight.zero_()
        net.bias.copy_(torch.tensor([0.0, 0.0, 3.0, 1.0]))  # greedy action 2 everywhere
    env = GridWorld()
    rng = np.random.default_rng(0)
    policy = EpsilonGreedy(net, env, 0.2, rng, CPU, torch.float32)
    state = env.as_states([0])[0]
    n = 20_000
    freq = np.bincount([policy(state) for _ in range(n)], minlength=4) / n
    np.testing.assert_allclose(freq, [0.05, 0.05, 0.85, 0.05], atol=0.01)
    warm = np.bincount([policy(state, epsilon=1.0) for _ in range(4000)], minlength=4) / 4000
    np.testing.assert_allclose(warm, 0.25, atol=0.03)


def test_grid_world_time_limit_gives_truncated_not_terminated() -> None:
    res, _ = run(train=train_cfg(steps=60), setting=setting_cfg(max_episode_steps=3, warmup=100))
    t = res.buffer.transitions()
    assert t.truncated.any() and not (t.truncated & t.terminated).any()
    lengths = np.bincount(t.episodes)
    for ep in np.unique(t.episodes[t.truncated]):
        rows = np.flatnonzero(t.episodes == ep)
        assert lengths[ep] == 3 and t.truncated[rows[-1]] and not t.truncated[rows[:-1]].any()
    assert not GridWorld().terminal_mask[t.next_states[t.truncated, 0].astype(int)].any()
    assert lengths.max() <= 3


def test_cart_pole_terminal_transitions_are_terminated_and_states_are_internal() -> None:
    env = CartPole()
    res, _ = run(
        env, train=train_cfg(steps=50), setting=setting_cfg(warmup=150, max_episode_steps=0)
    )
    t = res.buffer.transitions()
    assert t.terminated.sum() == res.episodes >= 3 and not t.truncated.any()
    assert np.all(t.rewards[t.terminated] == -5.0) and np.all(t.rewards[~t.terminated] == 1.0)
    nxt, rew, term = env.simulate(t.states, t.actions)  # the buffer holds the internal states
    np.testing.assert_allclose(nxt, t.next_states, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(term, t.terminated)
    short, _ = run(env, train=train_cfg(steps=20), setting=setting_cfg(max_episode_steps=5))
    t = short.buffer.transitions()  # an outer TimeLimit shortens gymnasium's own (500)
    assert t.truncated.any() and np.bincount(t.episodes).max() <= 5
    assert not (t.truncated & t.terminated).any()


def test_mask_and_bootstrap_differ_only_at_terminated_rows() -> None:
    env = GridWorld()
    res, net = run(train=train_cfg(steps=30), setting=setting_cfg(warmup=200))
    t = res.buffer.transitions()
    w = method_weights("td")
    rows = t.arrays()
    assert t.terminated.any() and t.truncated.any()
    for i in range(len(t)):
        one = {k: v[i : i + 1] for k, v in rows.items()}
        losses = [
            replay_loss(net, env, one, 0.95, w, term, CPU, torch.float32).item()
            for term in ("bootstrap", "mask")
        ]
        assert (losses[0] != losses[1]) == bool(t.terminated[i])


def test_mask_without_terminal_rows_is_bitwise_bootstrap() -> None:
    """Nothing terminal is reachable in one step from S: masking changes nothing (truncated
    rows are bootstrapped); on the cliff map it changes the run."""
    far = GridWorld(layout=("S..", "...", "..G"))
    s1 = setting_cfg(max_episode_steps=1)
    a, net_a = run(far, terminal="bootstrap", setting=s1, train=train_cfg(steps=40))
    b, net_b = run(far, terminal="mask", setting=s1, train=train_cfg(steps=40))
    assert a.buffer.transitions().truncated.all()
    assert a.final_loss == b.final_loss
    assert all(
        torch.equal(p, q) for p, q in zip(net_a.parameters(), net_b.parameters(), strict=True)
    )
    c, _ = run(terminal="bootstrap", train=train_cfg(steps=40))
    d, _ = run(terminal="mask", train=train_cfg(steps=40))
    assert c.final_loss != d.final_loss


def test_two_identical_runs_are_bitwise_equal() -> None:
    results = []
    for _ in range(2):
        logs: list[tuple[int, float, float]] = []
        res, net = run(method="rg", on_log=lambda *a, L=logs: L.append(a))
        results.append((res, logs, [p.detach().clone() for p in net.parameters()]))
    (r1, l1, p1), (r2, l2, p2) = results
    assert l1 == l2 and r1.final_loss == r2.final_loss
    assert r1.episode_returns == r2.episode_returns
    assert all(torch.equal(a, b) for a, b in zip(p1, p2, strict=True))
    t1, t2 = r1.buffer.transitions(), r2.buffer.transitions()
    assert all(np.array_equal(t1.arrays()[k], t2.arrays()[k]) for k in t1.arrays())
    r3, _ = run(method="rg", seed=1)
    assert r3.final_loss != r1.final_loss


def test_absurd_lr_diverges() -> None:
    with pytest.raises(DivergedError, match="loss is (nan|inf)"):
        run(train=train_cfg(lr=1e30, lr_decay=1.0))


def test_short_grid_world_run_records_returns_and_callbacks() -> None:
    env = GridWorld()
    logs: list[tuple[int, float, float]] = []
    stats: list[tuple[int, dict[str, float]]] = []
    evals: list[int] = []
    res, net = run(
        env,
        train=train_cfg(steps=300, log_every=100),
        setting=setting_cfg(max_episode_steps=20),
        on_log=lambda *a: logs.append(a),
        on_env=lambda s, d: stats.append((s, d)),
        on_eval=lambda s, n: evals.append(s),
        eval_every=150,
    )
    assert res.env_steps == 50 + 300 == len(res.buffer)
    assert res.episodes == len(res.episode_returns) > 5
    assert all(-1.2 <= r <= 1.0 for r in res.episode_returns)  # 20 steps x -0.01, +-1 at the end
    assert [s for s, _, _ in logs] == [0, 100, 200, 300]
    assert {s: lr for s, _, lr in logs}[200] == pytest.approx(2.5e-4)
    assert [s for s, _ in stats] == [0, 100, 200, 300] and evals == [0, 150, 300]
    assert stats[-1][1]["env_steps"] == 350 and stats[-1][1]["episodes"] == res.episodes
    assert stats[-1][1]["buffer_fill"] == pytest.approx(0.35)
    reported = [d["episode_return"] for _, d in stats if not math.isnan(d["episode_return"])]
    assert reported and all(-1.2 <= r <= 1.0 for r in reported)
    w = method_weights("td")
    full = buffer_loss(net, env, res.buffer, 0.95, w, "bootstrap", CPU, torch.float32)
    assert logs[-1][1] == res.final_loss == pytest.approx(full, rel=1e-6)
