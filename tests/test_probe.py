"""The Cart Pole terminal probe on hand-built Q-networks whose counts are known."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from tdrg.data.random_play import random_play
from tdrg.envs.classic import make_classic
from tdrg.probe import PROBE_SEED, terminal_probe

EPISODES = 20


def linear_q(weight: list[list[float]], bias: list[float]) -> nn.Linear:
    net = nn.Linear(len(weight[0]), len(weight))
    with torch.no_grad():
        net.weight.copy_(torch.tensor(weight))
        net.bias.copy_(torch.tensor(bias))
    return net


def test_constant_values() -> None:
    env = make_classic("cartpole")
    zero = [[0.0] * 4, [0.0] * 4]
    high = terminal_probe(linear_q(zero, [10.0, 0.0]), env, episodes=EPISODES)
    assert high == {
        "pre_terminal_above": EPISODES,
        "terminal_above": EPISODES,
        "episodes": EPISODES,
    }
    low = terminal_probe(linear_q(zero, [7.0, 7.6]), env, episodes=EPISODES)  # 7.6 < 7.69
    assert low == {"pre_terminal_above": 0, "terminal_above": 0, "episodes": EPISODES}


def test_gamma_sets_the_threshold() -> None:
    env = make_classic("cartpole")
    net = linear_q([[0.0] * 4, [0.0] * 4], [6.0, 0.0])  # 5 < 6 < 7.69
    assert terminal_probe(net, env, episodes=5)["terminal_above"] == 0
    assert terminal_probe(net, env, episodes=5, gamma=0.8)["terminal_above"] == 5


def test_pole_angle_values() -> None:
    """V = 38·|θ|: above 7.69 exactly when |θ| > 0.2024; counts read off the episodes' ends."""
    env = make_classic("cartpole")
    net = linear_q([[0.0, 0.0, 38.0, 0.0], [0.0, 0.0, -38.0, 0.0]], [0.0, 0.0])
    got = terminal_probe(net, env, episodes=EPISODES)
    data = random_play("cartpole", PROBE_SEED, EPISODES)
    pre, term = [], []
    for e in range(EPISODES):
        rows = np.flatnonzero(data.episodes == e)
        assert data.terminated[rows[-1]] and not data.terminated[rows[:-1]].any()
        pre.append(np.float32(data.states[rows[-1], 2]))
        term.append(np.float32(data.next_states[rows[-1], 2]))
    c = 1.0 / (1.0 - 0.87)
    expected_pre = int(sum(float(np.float32(38.0) * abs(t)) > c for t in pre))
    expected_term = int(sum(float(np.float32(38.0) * abs(t)) > c for t in term))
    assert got == {
        "pre_terminal_above": expected_pre,
        "terminal_above": expected_term,
        "episodes": EPISODES,
    }
    assert 0 < expected_pre < expected_term  # the pole leans further at the terminal state
    assert PROBE_SEED != 100
