"""The Cart Pole terminal probe on hand-built Q-networks whose counts are known."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from tdrg.config import EvalConfig, ProbeConfig
from tdrg.data.random_play import random_play
from tdrg.data.transitions import distinct
from tdrg.envs.classic import make_classic
from tdrg.evaluation.measurements import Point, TerminalProbe
from tdrg.evaluation.probe import PROBE_SEED, dataset_probe, terminal_probe
from tdrg.evaluation.regimes import state_sets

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


def test_dataset_probe_counts_the_training_episodes() -> None:
    """Default source: the run's own episodes, one per terminated transition (the paper's 100)."""
    env = make_classic("cartpole")
    t = random_play("cartpole", 100, EPISODES)
    data = distinct(t)
    net = linear_q([[0.0, 0.0, 38.0, 0.0], [0.0, 0.0, -38.0, 0.0]], [0.0, 0.0])
    got = dataset_probe(net, env, data)
    last = np.flatnonzero(t.terminated)
    assert len(last) == EPISODES
    c = 1.0 / (1.0 - 0.87)
    pre = [float(np.float32(38.0) * abs(np.float32(x))) > c for x in t.states[last, 2]]
    term = [float(np.float32(38.0) * abs(np.float32(x))) > c for x in t.next_states[last, 2]]
    assert got == {
        "pre_terminal_above": int(sum(pre)),
        "terminal_above": int(sum(term)),
        "episodes": EPISODES,
    }
    assert 0 < got["pre_terminal_above"] < got["terminal_above"]
    # the same net on fresh episodes counts other episodes
    assert terminal_probe(net, env, episodes=EPISODES) != got
    zero = [[0.0] * 4, [0.0] * 4]
    assert dataset_probe(linear_q(zero, [6.0, 0.0]), env, data, gamma=0.8) == {
        "pre_terminal_above": EPISODES,
        "terminal_above": EPISODES,
        "episodes": EPISODES,
    }


def test_evaluator_logs_the_chosen_source_and_both() -> None:
    env = make_classic("cartpole")
    data = distinct(random_play("cartpole", 100, 10))
    net = linear_q([[0.0, 0.0, 38.0, 0.0], [0.0, 0.0, -38.0, 0.0]], [0.0, 0.0])
    cfg = EvalConfig(every=0, episodes=1, draws=0, probe_episodes=7)

    greedy = np.zeros(len(data.states), dtype=np.int64)
    point = Point(1, data, np.zeros(len(data.states)), greedy, state_sets(env, data, greedy), 0.0)

    def probe(**kw) -> dict[str, float]:
        return (
            TerminalProbe(env, 0.87, ProbeConfig(**kw), cfg.probe_episodes)
            .final(net, point)
            .metrics
        )

    both = probe()
    assert both["probe_episodes"] == both["probe_dataset_episodes"] == 10
    assert both["probe_fresh_episodes"] == 7
    for k in ("pre_terminal_above", "terminal_above"):
        assert both[f"probe_{k}"] == both[f"probe_dataset_{k}"]
    fresh = probe(episodes="fresh", log_both=False)
    assert set(fresh) == {"probe_pre_terminal_above", "probe_terminal_above", "probe_episodes"}
    assert fresh["probe_episodes"] == 7
    for k in ("pre_terminal_above", "terminal_above", "episodes"):
        assert fresh[f"probe_{k}"] == both[f"probe_fresh_{k}"]
