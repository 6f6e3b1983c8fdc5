"""State sets, set means, regime labels and Grid World ground truth on known Q tables."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.random_play import random_play
from tdrg.data.transitions import Transitions, distinct
from tdrg.envs.classic import make_classic
from tdrg.envs.gridworld import GridWorld, value_iteration
from tdrg.evaluation.regimes import (
    StateSets,
    bootstrapped_values,
    grid_truth,
    regime,
    set_means,
    state_sets,
    survival_flags,
    threshold,
)
from tdrg.evaluation.rollout import greedy_actions, q_values
from tdrg.training.qnet import build_qnet
from tests.tables import TableQ, qstar_table

GAMMA = 0.95
START, GOAL, TRAPS = 10, 14, (11, 12, 13)
TERMINALS = [11, 12, 13, 14]
NONTERMINAL = list(range(11))


def mask(cells: list[int], n: int = 15) -> np.ndarray:
    m = np.zeros(n, dtype=bool)
    m[cells] = True
    return m


def analyse(world: GridWorld, table: np.ndarray) -> tuple[StateSets, np.ndarray, np.ndarray]:
    """Sets, V and greedy actions of a table net over the Grid World dataset's distinct states."""
    data = distinct(grid_dataset(world))
    np.testing.assert_array_equal(data.states[:, 0], np.arange(15))  # row u is cell u
    net = TableQ(table)
    values = q_values(net, world, data.states).max(axis=1)
    greedy = greedy_actions(net, world, data.states)
    return state_sets(world, data, greedy), values, greedy


def test_threshold() -> None:
    assert threshold(-0.01, 0.95) == pytest.approx(-0.2, abs=1e-15)
    assert threshold(1.0, 0.87) == pytest.approx(7.6923076923, abs=1e-9)
    assert threshold(-1.0, 0.93) == pytest.approx(-14.285714285714, abs=1e-9)


def test_optimal_table_good_regime_and_truth() -> None:
    world = GridWorld()
    table = qstar_table(world)
    sets, values, greedy = analyse(world, table)
    np.testing.assert_array_equal(sets.terminal, mask(TERMINALS))
    np.testing.assert_array_equal(sets.pre_terminal, mask([9]))  # only the cell above G
    np.testing.assert_array_equal(sets.other, mask([c for c in NONTERMINAL if c != 9]))
    assert sets.counts() == {"n_T": 4, "n_pT": 1, "n_O": 10}
    vstar, _ = value_iteration(world, GAMMA)
    means = set_means(values, sets)
    assert means["V_T"] == 0.0 and means["V_pT"] == 1.0
    others = [c for c in NONTERMINAL if c != 9]
    assert means["V_O"] == pytest.approx(float(np.mean(vstar[others])), abs=1e-12)
    assert regime("goal", values, sets, threshold(-0.01, GAMMA)) == "good"
    truth = grid_truth(world, GAMMA, values, greedy)
    assert truth["vstar_distance"] < 1e-12
    assert truth["policy_agreement"] == 1.0
    assert truth["optimal_return"] == pytest.approx(0.95, abs=1e-12)


def test_paper_bad_regime_table() -> None:
    """Residual 0 everywhere: non-terminal Q = c, goal (c − 1)/γ, traps (c + 1)/γ; greedy Up."""
    world = GridWorld()
    c = threshold(-0.01, GAMMA)
    table = np.full((15, 4), c)
    table[list(TRAPS)] = (c + 1.0) / GAMMA
    table[GOAL] = (c - 1.0) / GAMMA
    sets, values, greedy = analyse(world, table)
    np.testing.assert_array_equal(greedy[NONTERMINAL], 0)
    np.testing.assert_array_equal(sets.terminal, mask(TERMINALS))
    assert not sets.pre_terminal.any()  # Up never enters the bottom row
    np.testing.assert_array_equal(sets.other, mask(NONTERMINAL))
    means = set_means(values, sets)
    assert math.isnan(means["V_pT"])
    assert means["V_O"] == c
    assert means["V_T"] == pytest.approx((3 * (c + 1) + (c - 1)) / (4 * GAMMA), abs=1e-15)
    assert (c - 1) / GAMMA == pytest.approx(-1.263, abs=1e-3)  # the paper's goal value
    assert regime("goal", values, sets, c) == "bad"
    truth = grid_truth(world, GAMMA, values, greedy)
    assert truth["vstar_distance"] < 1e-10  # zero residual given its own terminal values
    assert truth["vstar_distance_mdp"] == pytest.approx(1.0 - c, abs=1e-12)  # above G
    assert truth["policy_agreement"] == 1 / 11  # Up is optimal at the start cell only


def test_greedy_into_traps_makes_pre_terminal_states() -> None:
    world = GridWorld()
    table = qstar_table(world)
    vstar, _ = value_iteration(world, GAMMA)
    table[START, 3] = vstar[START] + 0.5  # Right, into a trap
    table[8, 1] = 2.0  # Down, into a trap
    sets, values, greedy = analyse(world, table)
    assert greedy[START] == 3 and greedy[8] == 1
    np.testing.assert_array_equal(sets.pre_terminal, mask([8, 9, START]))
    np.testing.assert_array_equal(sets.other, mask([0, 1, 2, 3, 4, 5, 6, 7]))
    means = set_means(values, sets)
    assert means["V_pT"] == pytest.approx((2.0 + 1.0 + vstar[START] + 0.5) / 3, abs=1e-12)
    truth = grid_truth(world, GAMMA, values, greedy)
    assert truth["policy_agreement"] == 9 / 11
    assert truth["vstar_distance"] == pytest.approx(2.0 - vstar[8], abs=1e-12)


def test_policy_agreement_accepts_ties() -> None:
    """Top-row cells: Down and Right are both optimal (V* ties), either counts."""
    world = GridWorld()
    vstar, policy = value_iteration(world, GAMMA)
    for top_row_action in (1, 3):
        greedy = policy.copy()
        greedy[[0, 1, 2, 3]] = top_row_action
        assert grid_truth(world, GAMMA, vstar, greedy)["policy_agreement"] == 1.0
    with pytest.raises(ValueError, match="one entry per cell"):
        grid_truth(world, GAMMA, vstar[:5], policy)


def sets_of(t: list[int], pt: list[int], n: int) -> StateSets:
    terminal, pre = mask(t, n), mask(pt, n)
    return StateSets(terminal, pre, ~terminal & ~pre)


def test_goal_regime_rule() -> None:
    c = threshold(-1.0, 0.93)  # Mountain Car, c ≈ -14.29, margin 1.43
    sets = sets_of([0], [1], 6)  # state 0 terminal, 1 pre-terminal, 2..5 other
    flat = np.array([-16.4, c, c, c, c, c])
    assert regime("goal", flat, sets, c) == "bad"
    # far states at c (their true value), the pre-terminal one well above: good
    assert regime("goal", np.array([14.0, 13.0, c, c, c, c]), sets, c) == "good"
    # everything lifted well above c: good; flat at the threshold (even 11 % above) or below: bad
    assert regime("goal", np.full(6, c + 0.5 * abs(c)), sets, c) == "good"
    assert regime("goal", np.full(6, c + 0.11 * abs(c)), sets, c) == "bad"
    assert regime("goal", np.full(6, c + 0.09 * abs(c)), sets, c) == "bad"
    assert regime("goal", np.full(6, 2 * c), sets, c) == "bad"
    # no pre-terminal state: the median of the non-terminal values decides
    none = sets_of([0], [], 6)
    assert regime("goal", np.array([0.0, -10, -10, -10, -50, -50]), none, -50.0) == "good"
    assert regime("goal", np.array([0.0, -50, -50, -50, -10, -50]), none, -50.0) == "bad"


def test_rg_converging_onto_the_threshold_is_bad() -> None:
    """A measured RG run: every non-terminal cell at -0.177 +- 0.002 (c = -0.2), reward -1."""
    world = GridWorld()
    c = threshold(-0.01, 0.95)
    values = np.full(15, -0.177)
    values[[0, 7, 10]] = [-0.178, -0.174, -0.175]
    values[[11, 12, 13, 14]] = [0.542, 0.336, 0.420, -1.239]  # traps and goal
    terminal = world.terminal_mask.copy()
    sets = StateSets(terminal, np.zeros(15, bool), ~terminal)
    assert regime("goal", values, sets, c) == "bad"


def test_survival_regime_rule() -> None:
    c = threshold(1.0, 0.87)
    sets = sets_of([0, 1], [2, 3], 8)
    good = np.array([-40.0, -35.0, -30.0, -31.0, 7.0, 7.0, 6.5, 7.2])
    assert regime("survival", good, sets, c) == "good"
    bad = np.array([9.0, 8.5, 8.0, 8.2, 7.6, 7.7, 7.7, 7.6])
    assert regime("survival", bad, sets, c) == "bad"
    assert set_means(bad, sets) == pytest.approx({"V_T": 8.75, "V_pT": 8.1, "V_O": 7.65})
    # no pre-terminal state: that part is vacuous (NaN flag), the other two decide
    none = sets_of([0, 1], [], 8)
    assert regime("survival", bad, none, c) == "bad"
    assert regime("survival", good, none, c) == "good"
    flags = survival_flags(set_means(good, none), c)
    assert math.isnan(flags["regime_VpT_below"])
    assert flags["regime_VO_below"] == flags["regime_VT_below"] == 1.0
    with pytest.raises(ValueError, match="pendulum"):
        regime("pendulum", good, sets, c)  # an objective that is neither goal nor survival


def cartpole_tables(v_t: float, v_pt: float, v_o: float) -> tuple[StateSets, np.ndarray]:
    """A Q table over 8 Cart Pole states (2 terminal, 2 pre-terminal, 4 other), one-hot inputs.

    Each set's V = max Q is spread ±1 around the wanted mean, the other action 3 lower, so
    V_T, V_pT and V_O come out exactly as asked and the label depends on them alone.
    """
    spread = np.array([-1.0, 1.0])
    v = np.concatenate([v_t + spread, v_pt + spread, v_o + np.r_[spread, spread]])
    table = np.stack([v - 3.0, v], axis=1)  # greedy action 1 everywhere
    net = TableQ(table)
    values = net(torch.eye(8, dtype=torch.float64)).detach().numpy().max(axis=1)
    return sets_of([0, 1], [2, 3], 8), values


# (V_T, V_pT, V_O) at c = r/(1 − γ); "≪ c" and "small" mean below c − |c| = 0
CARTPOLE_CASES = {
    # the paper's TD: V_pT ≈ −30, V_T < −30, V_O ≈ 7 (γ 0.87) or ≈ 4 (γ 0.8): good
    "td_good": (lambda c: (-36.0, -30.0, c - 0.7), "good", (1, 1, 1)),
    # the paper's nine RG runs: V_pT and V_T above c (and V_O at or above it): bad
    "rg_bad": (lambda c: (c + 7.0, c + 1.0, c + 0.1), "bad", (0, 0, 0)),
    # the paper's tenth RG run: V_pT below c, V_T and V_O above: bad
    "rg_tenth": (lambda c: (c + 5.0, c - 1.0, c + 0.5), "bad", (0, 0, 0)),
    # V_pT below c but not far below, V_T small, V_O below: bad ("≪", not "<")
    "vpt_just_below": (lambda c: (-36.0, 0.5 * c, c - 0.7), "bad", (1, 0, 1)),
    # TD with V_O above c (measured at quick scale: 10.2): bad
    "vo_above": (lambda c: (-40.0, -31.5, c + 2.5), "bad", (0, 1, 1)),
    # V_pT far below, V_O below, but V_T not small: bad
    "vt_large": (lambda c: (2.0, -30.0, c - 0.7), "bad", (1, 1, 0)),
    # the paper's online RG: V_O ≈ 7 and V_pT below c, but not far, V_T above: bad
    "online_rg": (lambda c: (c + 2.0, c - 1.5, c - 0.7), "bad", (1, 0, 0)),
    # V_O above, V_pT just below c, V_T small: bad
    "vo_above_vpt_near": (lambda c: (-5.0, 0.5 * c, c + 1.0), "bad", (0, 0, 1)),
    # V_O above, V_T large, only V_pT far below: bad
    "only_vpt_far": (lambda c: (c + 3.0, -10.0, c + 1.0), "bad", (0, 1, 0)),
    # V_pT far below and V_T small, but a sliver of V_O above c: bad
    "vo_just_above": (lambda c: (-36.0, -30.0, c + 0.01), "bad", (0, 1, 1)),
}


@pytest.mark.parametrize("gamma", [0.87, 0.8])
@pytest.mark.parametrize("case", list(CARTPOLE_CASES))
def test_paper_cartpole_rule_on_q_tables(gamma: float, case: str) -> None:
    c = threshold(1.0, gamma)
    assert c == pytest.approx({0.87: 7.6923076923, 0.8: 5.0}[gamma], abs=1e-9)
    make, label, want = CARTPOLE_CASES[case]
    v_t, v_pt, v_o = make(c)
    sets, values = cartpole_tables(v_t, v_pt, v_o)
    means = set_means(values, sets)
    assert means == pytest.approx({"V_T": v_t, "V_pT": v_pt, "V_O": v_o}, abs=1e-12)
    flags = survival_flags(means, c)
    got = (flags["regime_VO_below"], flags["regime_VpT_below"], flags["regime_VT_below"])
    assert got == tuple(float(x) for x in want)
    assert regime("survival", values, sets, c) == label
    assert (label == "good") == all(want)
    # the old rule (V_pT > c is bad) would call the tenth RG run and V_O-above TD runs good
    if case in ("rg_tenth", "vo_above"):
        assert not v_pt > c


def test_cartpole_margins_sit_at_zero() -> None:
    """The "≪ c" and "small" levels are c − |c| = 0 for every γ; V_O must be below c itself."""
    for gamma in (0.87, 0.8, 0.5):
        c = threshold(1.0, gamma)
        at = survival_flags({"V_T": -1e-9, "V_pT": 1e-9, "V_O": c - 1e-9}, c)
        assert at == {"regime_VO_below": 1.0, "regime_VpT_below": 0.0, "regime_VT_below": 1.0}
        assert survival_flags({"V_T": 0.0, "V_pT": -1.0, "V_O": c}, c)["regime_VO_below"] == 0.0


def test_vstar_distance_follows_the_terminal_convention() -> None:
    """The zero-residual bad regime is 0 from the bootstrapped truth, 1 − c from the MDP's."""
    world = GridWorld()
    c = threshold(-0.01, GAMMA)
    table = np.full((15, 4), c)
    table[list(TRAPS)] = (c + 1.0) / GAMMA
    table[GOAL] = (c - 1.0) / GAMMA
    _, values, greedy = analyse(world, table)
    boot = grid_truth(world, GAMMA, values, greedy, "bootstrap")
    mask_ = grid_truth(world, GAMMA, values, greedy, "mask")
    assert boot["vstar_distance"] < 1e-10
    assert mask_["vstar_distance"] == pytest.approx(1.0 - c, abs=1e-12)
    assert boot["vstar_distance_mdp"] == mask_["vstar_distance_mdp"] == mask_["vstar_distance"]
    # the bootstrapped truth is value iteration with the run's terminal values held fixed
    held = bootstrapped_values(world, GAMMA, values)
    np.testing.assert_allclose(held[NONTERMINAL], c, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(held[TERMINALS], values[TERMINALS])
    vstar, _ = value_iteration(world, GAMMA)
    np.testing.assert_allclose(bootstrapped_values(world, GAMMA, np.zeros(15)), vstar, atol=1e-12)
    with pytest.raises(ValueError, match="terminal convention"):
        grid_truth(world, GAMMA, values, greedy, "clip")


def test_cartpole_pre_terminal_matches_gymnasium_steps() -> None:
    env = make_classic("cartpole")
    data = distinct(random_play("cartpole", 100, 10))
    net = build_qnet(env.feature_dim, [16], env.n_actions, seed=3, dtype=torch.float32)
    greedies = {
        "net": greedy_actions(net, env, data.states),
        "left": np.zeros(len(data.states), dtype=np.int64),
        "right": np.ones(len(data.states), dtype=np.int64),
    }
    gym_env = gym.make("CartPole-v1").unwrapped
    gym_env.reset(seed=0)
    found = {}
    for key, greedy in greedies.items():
        sets = state_sets(env, data, greedy)
        assert sets.terminal.sum() == 10  # one terminal state per episode
        assert not (sets.terminal & sets.pre_terminal).any()
        expected = np.zeros(len(data.states), dtype=bool)
        for u in np.flatnonzero(~sets.terminal):
            gym_env.state = data.states[u].copy()
            gym_env.steps_beyond_terminated = None
            _, _, terminated, _, _ = gym_env.step(int(greedy[u]))
            expected[u] = terminated
        np.testing.assert_array_equal(sets.pre_terminal, expected)
        assert 0 < expected.sum() < (~sets.terminal).sum()
        found[key] = expected
    # Euler steps move x and θ by the old velocities: whether the next state is terminal does
    # not depend on the action in Cart Pole, so every greedy policy has the same S_pT
    assert np.array_equal(found["left"], found["right"])
    assert np.array_equal(found["net"], found["left"])
    with pytest.raises(ValueError, match="distinct states"):
        state_sets(env, data, greedies["net"][:-1])


def test_mountaincar_pre_terminal_depends_on_the_greedy_action() -> None:
    """States just short of the goal, logged with "no push": S_pT follows the greedy action."""
    env = make_classic("mountaincar")
    pos, vel = np.meshgrid(np.linspace(0.46, 0.499, 14), np.linspace(0.0, 0.04, 9))
    states = np.stack([pos.ravel(), vel.ravel()], axis=1)
    logged = np.ones(len(states), dtype=np.int64)
    nxt, rewards, term = env.simulate(states, logged)
    n = len(states)
    data = distinct(
        Transitions(states, logged, rewards, nxt, term, np.zeros(n, bool), np.zeros(n, np.int64))
    )
    gym_env = gym.make("MountainCar-v0").unwrapped
    gym_env.reset(seed=0)
    found = {}
    for action in (0, 2):
        greedy = np.full(len(data.states), action, dtype=np.int64)
        sets = state_sets(env, data, greedy)
        assert sets.terminal.sum() == len(np.unique(nxt[term], axis=0))
        expected = np.zeros(len(data.states), dtype=bool)
        for u in np.flatnonzero(~sets.terminal):
            gym_env.state = data.states[u].copy()
            _, _, terminated, _, _ = gym_env.step(action)
            expected[u] = terminated
        np.testing.assert_array_equal(sets.pre_terminal, expected)
        found[action] = expected
    assert found[2].sum() > found[0].sum() > 0  # pushing right reaches the goal from more
