"""The Grid World dataset: all non-terminal cells × all actions, from the tabular model."""

from __future__ import annotations

import numpy as np

from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.transitions import Transitions, distinct
from tdrg.envs.gridworld import GridWorld

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


def row(t: Transitions, i: int) -> tuple[int, int, float, int, bool]:
    return (
        int(t.states[i, 0]),
        int(t.actions[i]),
        float(t.rewards[i]),
        int(t.next_states[i, 0]),
        bool(t.terminated[i]),
    )


def test_default_dataset_shape_and_types() -> None:
    t = grid_dataset(GridWorld())
    assert len(t) == 44
    assert t.states.shape == (44, 1) and t.states.dtype == np.float64
    assert t.next_states.shape == (44, 1) and t.next_states.dtype == np.float64
    assert t.actions.dtype == np.int64 and t.episodes.dtype == np.int64
    assert t.rewards.dtype == np.float64
    assert t.terminated.dtype == bool and t.truncated.dtype == bool
    assert not t.truncated.any()
    assert not t.episodes.any()


def test_default_dataset_order() -> None:
    t = grid_dataset(GridWorld())
    assert t.states[:, 0].tolist() == [float(c) for c in range(11) for _ in range(4)]
    assert t.actions.tolist() == [0, 1, 2, 3] * 11


def test_default_dataset_known_rows() -> None:
    t = grid_dataset(GridWorld())
    assert row(t, 0) == (0, UP, -0.01, 0, False)  # border: stay
    assert row(t, 3) == (0, RIGHT, -0.01, 1, False)
    assert row(t, 25) == (6, DOWN, -1.0, 11, True)  # into a trap
    assert row(t, 37) == (9, DOWN, 1.0, 14, True)  # into the goal
    assert row(t, 39) == (9, RIGHT, -0.01, 9, False)
    assert row(t, 40) == (10, UP, -0.01, 5, False)
    assert row(t, 41) == (10, DOWN, -0.01, 10, False)
    assert row(t, 43) == (10, RIGHT, -1.0, 11, True)  # start → first trap


def test_default_dataset_terminal_transitions() -> None:
    t = grid_dataset(GridWorld())
    ends = [(row(t, i)[0], row(t, i)[1]) for i in np.flatnonzero(t.terminated)]
    assert ends == [(6, DOWN), (7, DOWN), (8, DOWN), (9, DOWN), (10, RIGHT)]
    assert sorted(t.rewards[t.terminated].tolist()) == [-1.0, -1.0, -1.0, -1.0, 1.0]
    assert set(t.rewards[~t.terminated].tolist()) == {-0.01}


def test_default_dataset_touches_all_cells() -> None:
    assert len(distinct(grid_dataset(GridWorld())).states) == 15


def test_two_goal_map_dataset() -> None:
    t = grid_dataset(GridWorld(layout=("S.G", ".TG")))
    assert len(t) == 12
    assert t.states[:, 0].tolist() == [0.0] * 4 + [1.0] * 4 + [3.0] * 4
    assert row(t, 7) == (1, RIGHT, 1.0, 2, True)
    assert row(t, 9) == (3, DOWN, -0.01, 3, False)
    assert row(t, 11) == (3, RIGHT, -1.0, 4, True)
