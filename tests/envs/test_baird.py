"""Baird's star: the classic features, the behaviour's expected-update dataset, its facts."""

from __future__ import annotations

import numpy as np
import pytest

from tdrg.data.baird_dataset import baird_dataset
from tdrg.data.transitions import distinct
from tdrg.envs.baird import DASHED, SOLID, Baird, classic_features


def test_classic_features_are_sutton_and_bartos() -> None:
    phi = classic_features()
    assert phi.shape == (7, 8)
    for i in range(6):  # outer state i: 2 w_i + w_8
        expected = np.zeros(8)
        expected[i], expected[7] = 2, 1
        np.testing.assert_array_equal(phi[i], expected)
    np.testing.assert_array_equal(phi[6], [0, 0, 0, 0, 0, 0, 1, 2])  # w_7 + 2 w_8
    assert np.linalg.matrix_rank(phi) == 7  # every value function is representable


def test_dataset_is_the_behaviour_distribution() -> None:
    t = baird_dataset()
    assert len(t) == 49 and not t.terminated.any() and not t.rewards.any()
    s, a, nxt = t.states[:, 0], t.actions, t.next_states[:, 0]
    # states uniform (7 rows each); dashed 6/7, solid 1/7 of every state's rows
    assert np.bincount(s.astype(int)).tolist() == [7] * 7
    assert np.mean(a == DASHED) == pytest.approx(6 / 7)
    assert set(nxt[a == SOLID]) == {6.0}
    for st in range(7):  # dashed: each outer state once
        assert sorted(nxt[(s == st) & (a == DASHED)]) == list(range(6))
    assert len(distinct(t).states) == 7


def test_env_facts() -> None:
    env = Baird()
    assert env.linear_features and env.feature_dim == 8 and env.default_gamma == 0.99
    states = np.arange(7.0).reshape(-1, 1)
    assert (env.target_policy(states) == SOLID).all()
    nxt, r, term = env.simulate(states, np.full(7, SOLID))
    assert (nxt == 6).all() and not r.any() and not term.any()
    nxt, _, _ = env.simulate(states, np.full(7, DASHED))
    assert set(nxt[:, 0]) <= set(range(6))
    onehot = Baird(encoding="onehot")
    assert not onehot.linear_features and onehot.feature_dim == 7
    np.testing.assert_array_equal(onehot.features(states), np.eye(7))
    with pytest.raises(ValueError, match="encodings features"):
        Baird(encoding="coords")
    with pytest.raises(ValueError, match="0..6"):
        env.features(np.array([[7.0]]))
