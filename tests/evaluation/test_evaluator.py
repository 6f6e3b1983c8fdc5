"""Greedy-policy evaluation: batched rollouts on Grid World and against gymnasium itself."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn

from tdrg.envs.classic import PaperReward, make_classic
from tdrg.envs.gridworld import GridWorld
from tdrg.evaluation.rollout import (
    greedy_actions,
    q_values,
    rollout,
    rollout_many,
)
from tests.helpers import greedy_return
from tests.tables import TableQ, qstar_table

GAMMA = 0.95
START, GOAL, TRAPS = 10, 14, (11, 12, 13)  # the default 3×5 map, row-major cells


def linear_q(weight: list[list[float]], dtype: torch.dtype = torch.float32) -> nn.Linear:
    """A linear Q-network with the given weights and zero bias."""
    w = torch.as_tensor(weight, dtype=dtype)
    net = nn.Linear(w.shape[1], w.shape[0]).to(dtype)
    with torch.no_grad():
        net.weight.copy_(w)
        net.bias.zero_()
    return net


def repeated_sum(x: float, n: int) -> float:
    total = 0.0
    for _ in range(n):
        total += x
    return total


def test_q_values_and_greedy_read_the_table() -> None:
    world = GridWorld()
    table = qstar_table(world)
    net = TableQ(table)
    cells = world.as_states(np.arange(world.n_states))
    q = q_values(net, world, cells)
    assert q.dtype == np.float64 and q.shape == (15, 4)
    np.testing.assert_array_equal(q, table)
    np.testing.assert_array_equal(greedy_actions(net, world, cells), np.argmax(table, axis=1))
    assert all(not p.requires_grad or p.grad is None for p in net.parameters())


def test_eval_starts_gridworld_is_the_start_cell() -> None:
    starts = GridWorld().eval_starts(3, seed=7)
    assert starts.dtype == np.float64
    np.testing.assert_array_equal(starts, [[START], [START], [START]])


@pytest.mark.parametrize("name", ["cartpole", "mountaincar", "acrobot"])
def test_eval_starts_classic_match_gymnasium_reset(name: str) -> None:
    env = make_classic(name)
    starts = env.eval_starts(4, seed=1000)
    assert starts.shape == (4, env.state_dim) and starts.dtype == np.float64
    for i in range(4):
        g = gym.make(env.gym_id)
        g.reset(seed=1000 + i)
        np.testing.assert_array_equal(starts[i], np.asarray(g.unwrapped.state, dtype=np.float64))
    assert len(np.unique(starts, axis=0)) == 4
    assert not np.array_equal(env.eval_starts(4, seed=2000), starts)


def test_gridworld_rollout_optimal_table() -> None:
    world = GridWorld()
    net = TableQ(qstar_table(world))
    starts = world.as_states([START, 9, 0])
    r = rollout(net, world, starts, horizon=100)
    np.testing.assert_array_equal(r.lengths, [6, 1, 6])
    np.testing.assert_array_equal(r.terminated, [True, True, True])
    np.testing.assert_array_equal(r.success, [True, True, True])
    np.testing.assert_array_equal(r.final_states, [[GOAL]] * 3)
    expected = repeated_sum(-0.01, 5) + 1.0
    np.testing.assert_array_equal(r.returns, [expected, 1.0, expected])
    assert greedy_return(net, world, world.eval_starts(2, 0)) == expected


def test_gridworld_rollout_flat_table_never_terminates() -> None:
    """All Q equal: argmax ties give Up everywhere, the agent ends stuck in the top row."""
    world = GridWorld()
    net = TableQ(np.full((15, 4), -0.2))
    r = rollout(net, world, world.eval_starts(2, 0), horizon=100)
    np.testing.assert_array_equal(r.lengths, [100, 100])
    np.testing.assert_array_equal(r.terminated, [False, False])
    np.testing.assert_array_equal(r.success, [False, False])
    np.testing.assert_array_equal(r.final_states, [[0], [0]])
    np.testing.assert_array_equal(r.returns, [repeated_sum(-0.01, 100)] * 2)
    assert r.success_rate == 0.0


def test_gridworld_rollout_into_a_trap_is_no_success() -> None:
    world = GridWorld()
    table = qstar_table(world)
    table[START, 3] = 5.0  # Right, into the first trap
    r = rollout(TableQ(table), world, world.eval_starts(1, 0), horizon=100)
    assert r.lengths.tolist() == [1] and r.terminated.tolist() == [True]
    assert r.success.tolist() == [False] and r.returns.tolist() == [-1.0]
    assert r.final_states.tolist() == [[TRAPS[0]]]


def test_horizon_cuts_episodes() -> None:
    world = GridWorld()
    r = rollout(TableQ(qstar_table(world)), world, world.eval_starts(1, 0), horizon=3)
    assert r.lengths.tolist() == [3] and not r.terminated[0] and not r.success[0]
    assert r.final_states.tolist() == [[7]]  # Up, Right, Right from the start


def gym_rollouts(
    name: str, net: nn.Module, seed: int, n: int, horizon: int | None
) -> tuple[list[float], list[int], list[bool], np.ndarray]:
    """Single-env gymnasium episodes with the paper's rewards, actions from its observations.

    horizon None: gymnasium's own time limit for the env.
    """
    spec = make_classic(name)
    returns, lengths, terms, finals = [], [], [], []
    limit = {} if horizon is None else {"max_episode_steps": horizon}
    for i in range(n):
        env = PaperReward(
            gym.make(spec.gym_id, **limit),
            spec.step_reward,
            spec.terminal_reward,
        )
        obs, _ = env.reset(seed=seed + i)
        total, steps = 0.0, 0
        while True:
            with torch.no_grad():
                q = net(torch.as_tensor(np.asarray(obs, dtype=np.float32))[None]).numpy()
            obs, reward, terminated, truncated, _ = env.step(int(np.argmax(q[0])))
            total += float(reward)
            steps += 1
            if terminated or truncated:
                break
        returns.append(total)
        lengths.append(steps)
        terms.append(bool(terminated))
        finals.append(np.asarray(env.unwrapped.state, dtype=np.float64))
        env.close()
    return returns, lengths, terms, np.asarray(finals)


CARTPOLE_NETS = {
    "balance": [[0.0, 0.0, -1.0, -1.0], [0.0, 0.0, 1.0, 1.0]],  # push toward the pole's fall
    "push_left": [[0.0] * 4, [0.0] * 4],  # Q ties: action 0 (left) always, falls fast
}
MOUNTAINCAR_NETS = {
    "pump": [[0.0, -1.0], [0.0, 0.0], [0.0, 1.0]],  # accelerate along the velocity
    "idle": [[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]],  # mostly no push: never reaches the goal
}


@pytest.mark.parametrize(
    ("name", "weights", "horizon"),
    [("cartpole", w, 500) for w in CARTPOLE_NETS.values()]
    + [("mountaincar", w, 1000) for w in MOUNTAINCAR_NETS.values()],
    ids=[f"cartpole-{k}" for k in CARTPOLE_NETS] + [f"mountaincar-{k}" for k in MOUNTAINCAR_NETS],
)
def test_batched_rollout_matches_gymnasium(
    name: str, weights: list[list[float]], horizon: int
) -> None:
    env = make_classic(name)
    net = linear_q(weights)
    seed, n = 4242, 6
    r = rollout(net, env, env.eval_starts(n, seed), horizon)
    returns, lengths, terms, finals = gym_rollouts(name, net, seed, n, horizon)
    np.testing.assert_array_equal(r.lengths, lengths)
    np.testing.assert_array_equal(r.terminated, terms)
    np.testing.assert_array_equal(r.returns, returns)
    np.testing.assert_allclose(r.final_states, finals, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(r.success, env.success(finals, r.terminated, r.lengths, horizon))


def test_classic_success_rules() -> None:
    cp = make_classic("cartpole")
    balance = rollout(linear_q(CARTPOLE_NETS["balance"]), cp, cp.eval_starts(4, 9), 500)
    assert balance.success.all() and (balance.lengths == 500).all()
    assert balance.returns.tolist() == [500.0] * 4
    fall = rollout(linear_q(CARTPOLE_NETS["push_left"]), cp, cp.eval_starts(4, 9), 500)
    assert fall.terminated.all() and not fall.success.any()
    np.testing.assert_array_equal(fall.returns, fall.lengths - 1 - 5.0)

    mc = make_classic("mountaincar")
    pump = rollout(linear_q(MOUNTAINCAR_NETS["pump"]), mc, mc.eval_starts(4, 9), 1000)
    assert pump.success.all() and pump.terminated.all()
    np.testing.assert_array_equal(pump.returns, -(pump.lengths - 1.0) + 1.0)
    idle = rollout(linear_q(MOUNTAINCAR_NETS["idle"]), mc, mc.eval_starts(4, 9), 300)
    assert not idle.success.any() and idle.returns.tolist() == [-300.0] * 4


def test_episode_success_table() -> None:
    term = np.array([True, False, True, False])
    lengths = np.array([10, 500, 500, 20])
    for name in ("mountaincar", "acrobot"):
        got = make_classic(name).success(np.zeros((4, 4)), term, lengths, 500)
        np.testing.assert_array_equal(got, term)
    got = make_classic("cartpole").success(np.zeros((4, 4)), term, lengths, 500)
    np.testing.assert_array_equal(got, [False, True, False, False])
    world = GridWorld()
    finals = world.as_states([GOAL, 3, TRAPS[1], START])
    got = world.success(finals, np.array([True, False, True, False]), lengths, 100)
    np.testing.assert_array_equal(got, [True, False, False, False])


ACROBOT_NETS = {
    # torque along dθ2: swings up in about 80 steps
    "pump": [[0.0, 0.0, 0.0, 0.0, 0.0, -1.0], [0.0] * 6, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]],
    "hang": [[0.0] * 6, [1.0] + [0.0] * 5, [0.0] * 6],
}
NETS = {"cartpole": CARTPOLE_NETS, "mountaincar": MOUNTAINCAR_NETS, "acrobot": ACROBOT_NETS}


def test_default_horizons_cut_episodes_where_gymnasium_does() -> None:
    """A never-ending policy, evaluated with the default horizon, against gymnasium's own env.

    Cart Pole and Acrobot stop where gymnasium's v1 time limit truncates the same episode;
    Grid World where its own env truncates; Mountain Car runs past gymnasium's 200 steps.
    """
    balance = linear_q(CARTPOLE_NETS["balance"])
    cp = make_classic("cartpole")
    assert greedy_return(balance, cp, cp.eval_starts(2, 77)) == 500.0
    returns, lengths, terms, _ = gym_rollouts("cartpole", balance, 77, 2, None)
    assert returns == [500.0, 500.0] and lengths == [500, 500] and not any(terms)

    ac = make_classic("acrobot")
    hang = linear_q(ACROBOT_NETS["hang"])  # no torque: never swings up
    r = rollout(hang, ac, ac.eval_starts(2, 77), ac.horizon)
    returns, lengths, terms, _ = gym_rollouts("acrobot", hang, 77, 2, None)
    assert greedy_return(hang, ac, ac.eval_starts(2, 77)) == -500.0
    assert r.lengths.tolist() == lengths == [500, 500] and returns == [-500.0, -500.0]

    mc = make_classic("mountaincar")
    idle = linear_q(MOUNTAINCAR_NETS["idle"])
    assert greedy_return(idle, mc, mc.eval_starts(2, 77)) == -1000.0
    _, lengths, terms, _ = gym_rollouts("mountaincar", idle, 77, 2, None)
    assert lengths == [200, 200] and not any(terms)  # gymnasium's limit is 5x shorter

    world = GridWorld()
    flat = TableQ(np.full((15, 4), -0.2))
    g = world.make()
    g.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, _ = g.step(0)  # Up, the flat table's greedy action
        steps += 1
        assert not terminated
    assert greedy_return(flat, world, world.eval_starts(1, 0)) == repeated_sum(-0.01, steps)
    assert steps == 100


@pytest.mark.parametrize("name", ["cartpole", "mountaincar", "acrobot"])
def test_rollout_many_matches_gymnasium_step_by_step(name: str) -> None:
    """Several fixed nets in one batched rollout, each against gymnasium's own single env."""
    env = make_classic(name)
    nets = [linear_q(w) for w in NETS[name].values()]
    seed, n, horizon = 5151, 4, 300
    many = rollout_many(nets, env, env.eval_starts(n, seed), horizon)
    outcomes = []
    for net, got in zip(nets, many, strict=True):
        returns, lengths, terms, finals = gym_rollouts(name, net, seed, n, horizon)
        np.testing.assert_array_equal(got.lengths, lengths)
        np.testing.assert_array_equal(got.terminated, terms)
        np.testing.assert_array_equal(got.returns, returns)
        np.testing.assert_allclose(got.final_states, finals, rtol=0, atol=1e-9)
        outcomes.append(tuple(lengths))
    assert outcomes[0] != outcomes[1]  # the nets behave differently, so the pairing is tested
    assert any(r.terminated.any() for r in many) and not all(r.terminated.all() for r in many)
