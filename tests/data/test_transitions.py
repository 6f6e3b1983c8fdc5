"""The distinct-state form indexes the same samples."""

from __future__ import annotations

import numpy as np

from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.transitions import Transitions, distinct
from tdrg.envs.gridworld import GridWorld


def test_distinct_rows_reproduce_every_sample() -> None:
    s = np.array([[0.0, 1.0], [0.5, 0.5], [0.0, 1.0]])
    sp = np.array([[0.5, 0.5], [2.0, 2.0], [0.5, 0.5]])
    t = Transitions(
        states=s,
        actions=np.array([0, 1, 0]),
        rewards=np.array([1.0, 2.0, 3.0]),
        next_states=sp,
        terminated=np.array([False, True, False]),
        truncated=np.zeros(3, bool),
        episodes=np.zeros(3, np.int64),
    )
    d = distinct(t)
    assert len(d.states) == 3  # (0,1), (0.5,0.5), (2,2)
    np.testing.assert_array_equal(d.states[d.s_idx], s)
    np.testing.assert_array_equal(d.states[d.next_idx], sp)


def test_grid_world_touches_all_fifteen_cells() -> None:
    d = distinct(grid_dataset(GridWorld()))
    assert len(d.states) == 15 and len(d.s_idx) == 44
