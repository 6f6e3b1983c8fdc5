"""The replay buffer: ring order, uniform seeded sampling, truncated vs terminated."""

from __future__ import annotations

import numpy as np
import pytest

from tdrg.data.replay import ReplayBuffer


def filled(capacity: int, n: int, seed: int = 0) -> ReplayBuffer:
    """A buffer after `n` adds whose transition k has state (k, -k) and action k."""
    buf = ReplayBuffer(capacity, state_dim=2, seed=seed)
    for k in range(n):
        buf.add(np.array([k, -k]), k, 0.5 * k, np.array([k + 1, -k - 1]), False, False, k // 2)
    return buf


def test_wrap_around_drops_the_oldest_and_keeps_order() -> None:
    buf = filled(5, 8)
    assert len(buf) == 5 and buf.full
    t = buf.transitions()
    np.testing.assert_array_equal(t.actions, [3, 4, 5, 6, 7])
    np.testing.assert_array_equal(t.states[:, 0], [3, 4, 5, 6, 7])
    np.testing.assert_array_equal(t.next_states[:, 1], [-4, -5, -6, -7, -8])
    np.testing.assert_array_equal(t.rewards, [1.5, 2.0, 2.5, 3.0, 3.5])
    np.testing.assert_array_equal(t.episodes, [1, 2, 2, 3, 3])
    assert t.states.dtype == np.float64 and t.actions.dtype == np.int64


def test_partial_buffer_is_in_insertion_order() -> None:
    t = filled(5, 3).transitions()
    assert len(t) == 3
    np.testing.assert_array_equal(t.actions, [0, 1, 2])


def test_sampling_is_uniform_with_replacement() -> None:
    buf = filled(10, 14)  # content: transitions 4..13
    batch = buf.sample(50_000)
    assert set(batch) >= {"states", "actions", "rewards", "next_states", "terminated", "truncated"}
    counts = np.bincount(batch["actions"], minlength=14)
    assert counts[:4].sum() == 0
    freq = counts[4:] / 50_000
    assert np.all(np.abs(freq - 0.1) < 0.01)
    # rows stay whole: each sampled state matches its action
    np.testing.assert_array_equal(batch["states"][:, 0], batch["actions"])
    assert len(buf.sample(3)["actions"]) == 3 and len(buf.sample(30)["actions"]) == 30


def test_same_seed_same_samples() -> None:
    a, b, c = filled(10, 14, seed=7), filled(10, 14, seed=7), filled(10, 14, seed=8)
    draws_a = [a.sample(16)["actions"] for _ in range(3)]
    draws_b = [b.sample(16)["actions"] for _ in range(3)]
    draws_c = [c.sample(16)["actions"] for _ in range(3)]
    assert all(np.array_equal(x, y) for x, y in zip(draws_a, draws_b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(draws_a, draws_c, strict=True))


def test_time_limit_is_truncated_and_a_terminal_end_is_terminated() -> None:
    buf = ReplayBuffer(4, state_dim=1, seed=0)
    buf.add(np.zeros(1), 0, 0.0, np.ones(1), terminated=False, truncated=True)
    buf.add(np.zeros(1), 0, 0.0, np.ones(1), terminated=True, truncated=True)  # both at the limit
    buf.add(np.zeros(1), 0, 0.0, np.ones(1), terminated=True, truncated=False)
    t = buf.transitions()
    np.testing.assert_array_equal(t.terminated, [False, True, True])
    np.testing.assert_array_equal(t.truncated, [True, False, False])


def test_bad_arguments() -> None:
    with pytest.raises(ValueError):
        ReplayBuffer(0, 1)
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(3, 1).sample(2)
