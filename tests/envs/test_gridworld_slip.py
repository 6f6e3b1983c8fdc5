"""Grid World with slip: the sampled moves, the exact expected backup, V* by value iteration."""

from __future__ import annotations

import numpy as np
import pytest

from tdrg.data.grid_dataset import grid_dataset, slip_dataset
from tdrg.envs.gridworld import GridWorld, value_iteration
from tdrg.evaluation.slip import slip_success


def test_slip_zero_is_the_paper_world_to_the_bit() -> None:
    a, b = GridWorld(), GridWorld(slip=0.0)
    v = np.random.default_rng(0).normal(size=a.n_states)
    assert np.array_equal(b.backup(v, 0.95), a.reward_table + 0.95 * v[a.next_state_table])
    va, pa = value_iteration(a, 0.95)
    vb, pb = value_iteration(b, 0.95)
    assert np.array_equal(va, vb) and np.array_equal(pa, pb)


@pytest.mark.parametrize("p", [0.1, 0.3])
def test_sampled_moves_follow_the_slip(p: float) -> None:
    """From the start, Up is intended: it happens with prob. 1 − p + p/4, each other move p/4."""
    w = GridWorld(slip=p)
    n = 200_000
    starts = w.as_states(np.full(n, w.start))
    nxt, _, _ = w.sample(starts, np.zeros(n, dtype=np.int64), np.random.default_rng(1))
    expected_next = w.next_state_table[w.start]  # Up, Down, Left, Right (Down/Left: stay)
    freq = {c: np.mean(nxt[:, 0] == c) for c in set(expected_next)}
    want: dict[int, float] = {}
    for a, c in enumerate(expected_next):
        want[c] = want.get(c, 0.0) + (1 - p if a == 0 else 0.0) + p / 4
    for c, f in freq.items():
        assert f == pytest.approx(want[c], abs=4 * np.sqrt(want[c] / n))


def test_vstar_under_slip_is_the_fixed_point_of_the_enumerated_expectation() -> None:
    """V* satisfies V(s) = max_a [(1 − p)(r + γV(f(s, a))) + p · mean_b (r + γV(f(s, b)))],
    written out by enumerating the outcomes, and slipping lowers every non-terminal value."""
    p, g = 0.2, 0.95
    w = GridWorld(slip=p)
    v, policy = value_iteration(w, g)
    nxt, rew = w.next_state_table, w.reward_table
    for s in w.nonterminal_states:
        q = []
        for a in range(4):
            outcomes = [(1 - p + p / 4 if b == a else p / 4, b) for b in range(4)]
            q.append(sum(pr * (rew[s, b] + g * v[nxt[s, b]]) for pr, b in outcomes))
        assert v[s] == pytest.approx(max(q), abs=1e-10)
        assert q[policy[s]] == pytest.approx(max(q), abs=1e-9)
    v0, _ = value_iteration(GridWorld(), g)
    cells = w.nonterminal_states
    assert (v[cells] < v0[cells]).all()


def test_slip_dataset_samples_each_pair_and_is_seeded() -> None:
    w = GridWorld(slip=0.3)
    t = slip_dataset(w, samples=10, seed=0)
    assert len(t) == len(grid_dataset(w)) * 10
    again = slip_dataset(w, samples=10, seed=0)
    assert np.array_equal(t.next_states, again.next_states)
    assert not np.array_equal(t.next_states, slip_dataset(w, 10, seed=1).next_states)
    # the reward is the move's: entering a trap pays -1, the goal +1, else the step reward
    cells = t.next_states[:, 0].astype(int)
    cell_reward = np.where(np.isin(cells, w.layout.traps), -1.0, -0.01)
    cell_reward = np.where(np.isin(cells, w.layout.goals), 1.0, cell_reward)
    assert np.array_equal(t.rewards, cell_reward)


def test_optimal_policy_succeeds_more_under_less_slip() -> None:
    rates = []
    for p in (0.0, 0.1, 0.3):
        w = GridWorld(slip=p)
        _, policy = value_iteration(w, 0.95)
        rates.append(slip_success(w, policy, 2000, 100))
    assert rates[0] == 1.0 and rates[0] > rates[1] > rates[2] > 0.5
    with pytest.raises(ValueError, match=r"slip must be in \[0, 1\)"):
        GridWorld(slip=1.0)


def test_the_datasets_own_optimal_policy_is_the_true_one_with_enough_draws() -> None:
    """model_optimal: value iteration on the model a dataset draws. On the deterministic
    world's full dataset it is value iteration's policy to the action; with many draws under
    the slip it converges on the true optimum's success; with the presets' 10 draws it may fall
    short of it (what slip_success_model_gap measures TD against, issue 36 item 2)."""
    from tdrg.evaluation.slip import model_optimal

    w0 = GridWorld(slip=0.0)
    _, truth = value_iteration(w0, 0.95)
    assert np.array_equal(model_optimal(w0, grid_dataset(w0), 0.95), truth)
    w = GridWorld(slip=0.2)
    _, truth = value_iteration(w, 0.95)
    best = slip_success(w, truth, 2000, 100)
    many = slip_success(w, model_optimal(w, slip_dataset(w, samples=2000, seed=0), 0.95), 2000, 100)
    assert abs(many - best) < 0.01
    few = slip_success(w, model_optimal(w, slip_dataset(w, samples=10, seed=0), 0.95), 2000, 100)
    assert few <= best + 0.01  # no policy beats the optimum (beyond the rollouts' noise)
