"""Grid World: map parsing, tabular model, features, gymnasium env and value iteration.

Default map cell indices (row-major)::

     0  1  2  3  4        . . . . .
     5  6  7  8  9        . . . . .
    10 11 12 13 14        S T T T G
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from tdrg.envs.gridworld import (
    DEFAULT_LAYOUT,
    GridWorld,
    GridWorldEnv,
    optimal_return,
    parse_layout,
    value_iteration,
)

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


def step(env: GridWorld, cell: int, action: int) -> tuple[int, float, bool]:
    nxt, rew, term = env.simulate(np.array([[cell]], dtype=np.float64), np.array([action]))
    return int(nxt[0, 0]), float(rew[0]), bool(term[0])


# --- parsing ---------------------------------------------------------------------------


def test_parse_default_layout() -> None:
    lay = parse_layout(DEFAULT_LAYOUT)
    assert (lay.height, lay.width) == (3, 5)
    assert lay.start == 10
    assert lay.traps == (11, 12, 13)
    assert lay.goals == (14,)
    assert lay.terminals == (11, 12, 13, 14)
    assert lay.cells == tuple(range(15))
    assert lay.index(2, 4) == 14 and lay.coords(8) == (1, 3)


def test_parse_accepts_one_multiline_string() -> None:
    assert parse_layout("\n  .....\n  .....\n  STTTG\n") == parse_layout(DEFAULT_LAYOUT)


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ((), "empty map: no cells"),
        (("", ""), "empty map: no cells"),
        (("S..", "..", "..G"), "ragged map: row 1 has length 2, row 0 has 3"),
        (("S.G", ".x."), "unknown character 'x' at row 1, column 1 (allowed: . S T G)"),
        (("..G", "..."), "map needs exactly one start 'S', found 0"),
        (("S.G", "..S"), "map needs exactly one start 'S', found 2"),
        (("S..", ".T."), "map needs at least one goal 'G', found none"),
    ],
)
def test_parse_errors(rows: tuple[str, ...], message: str) -> None:
    with pytest.raises(ValueError) as err:
        parse_layout(rows)
    assert str(err.value) == message


# --- tabular model and simulate ---------------------------------------------------------


def test_defaults() -> None:
    env = GridWorld()
    assert env.name == "gridworld"
    assert (env.n_actions, env.state_dim, env.feature_dim) == (4, 1, 15)
    assert env.default_gamma == 0.95
    assert env.step_reward == -0.01
    assert (env.goal_reward, env.trap_reward) == (1.0, -1.0)
    assert env.n_states == 15 and env.start == 10
    assert env.terminal_mask.tolist() == [False] * 11 + [True] * 4
    assert env.nonterminal_states.tolist() == list(range(11))


@pytest.mark.parametrize(
    ("cell", "action", "expected"),
    [
        (0, UP, (0, -0.01, False)),  # border: stay
        (0, LEFT, (0, -0.01, False)),
        (4, RIGHT, (4, -0.01, False)),
        (10, DOWN, (10, -0.01, False)),
        (10, LEFT, (10, -0.01, False)),
        (0, RIGHT, (1, -0.01, False)),
        (0, DOWN, (5, -0.01, False)),
        (7, UP, (2, -0.01, False)),
        (10, UP, (5, -0.01, False)),
        (10, RIGHT, (11, -1.0, True)),  # start → first trap
        (7, DOWN, (12, -1.0, True)),
        (8, DOWN, (13, -1.0, True)),
        (9, DOWN, (14, 1.0, True)),  # cell above G
        (14, LEFT, (14, 0.0, True)),  # from a terminal cell: stay, reward 0
        (11, UP, (11, 0.0, True)),
    ],
)
def test_single_transitions(cell: int, action: int, expected: tuple[int, float, bool]) -> None:
    assert step(GridWorld(), cell, action) == pytest.approx(expected)


def test_cell_left_of_goal_right_reaches_goal() -> None:
    env = GridWorld(layout=(".....", ".....", "STT.G"))
    assert step(env, 13, RIGHT) == (14, 1.0, True)


def test_simulate_is_batched_and_typed() -> None:
    env = GridWorld()
    states = np.array([[10.0], [9.0], [3.0]])
    nxt, rew, term = env.simulate(states, np.array([RIGHT, DOWN, LEFT]))
    assert nxt.shape == (3, 1) and nxt.dtype == np.float64
    assert nxt[:, 0].tolist() == [11.0, 14.0, 2.0]
    assert rew.tolist() == [-1.0, 1.0, -0.01]
    assert term.dtype == bool and term.tolist() == [True, True, False]


def test_tables_match_hand_values() -> None:
    env = GridWorld()
    assert env.next_state_table.shape == (15, 4)
    assert env.next_state_table[6].tolist() == [1, 11, 5, 7]
    assert env.reward_table[6].tolist() == [-0.01, -1.0, -0.01, -0.01]
    assert env.next_state_table[14].tolist() == [14, 14, 14, 14]
    assert env.reward_table[14].tolist() == [0.0, 0.0, 0.0, 0.0]


def test_reward_overrides() -> None:
    env = GridWorld(step_reward=-0.1, goal_reward=5.0, trap_reward=-3.0, gamma=0.85)
    assert env.default_gamma == 0.85
    assert step(env, 0, UP) == pytest.approx((0, -0.1, False))
    assert step(env, 9, DOWN) == (14, 5.0, True)
    assert step(env, 10, RIGHT) == (11, -3.0, True)


def test_simulate_rejects_bad_input() -> None:
    env = GridWorld()
    with pytest.raises(ValueError, match="cell indices"):
        env.simulate(np.array([[15.0]]), np.array([0]))
    with pytest.raises(ValueError, match="cell indices"):
        env.simulate(np.array([[1.5]]), np.array([0]))
    with pytest.raises(ValueError, match="actions"):
        env.simulate(np.array([[1.0]]), np.array([4]))


# --- features -------------------------------------------------------------------------


def test_onehot_features() -> None:
    f = GridWorld().features(np.array([[0.0], [14.0], [7.0]]))
    assert f.shape == (3, 15) and f.dtype == np.float32
    expected = np.zeros((3, 15), dtype=np.float32)
    expected[0, 0] = expected[1, 14] = expected[2, 7] = 1.0
    np.testing.assert_array_equal(f, expected)


def test_coords_features() -> None:
    env = GridWorld(encoding="coords")
    assert env.feature_dim == 2
    f = env.features(np.array([[0.0], [14.0], [7.0], [10.0], [3.0]]))
    assert f.dtype == np.float32
    np.testing.assert_allclose(f, [[0, 0], [1, 1], [0.5, 0.5], [1, 0], [0, 0.75]])


def test_unknown_encoding() -> None:
    with pytest.raises(ValueError, match="unknown encoding 'pixels'"):
        GridWorld(encoding="pixels")


# --- gymnasium env ----------------------------------------------------------------------


def test_make_gives_gymnasium_env() -> None:
    env = GridWorld().make()
    assert isinstance(env, gym.Env) and isinstance(env, GridWorldEnv)
    assert env.action_space == gym.spaces.Discrete(4)
    assert env.observation_space == gym.spaces.Discrete(15)
    assert env.max_episode_steps == 100
    check_env(env, skip_render_check=True)


def test_env_reset_and_step_to_goal() -> None:
    env = GridWorld().make()
    assert env.reset(seed=0) == (10, {})
    path = [UP, RIGHT, RIGHT, RIGHT, RIGHT, DOWN]
    out = [env.step(a) for a in path]
    assert [o[0] for o in out] == [5, 6, 7, 8, 9, 14]
    assert [o[1] for o in out] == [-0.01] * 5 + [1.0]
    assert [o[2] for o in out] == [False] * 5 + [True]
    assert not any(o[3] for o in out)


def test_env_trap_terminates() -> None:
    env = GridWorld().make()
    env.reset()
    assert env.step(RIGHT) == (11, -1.0, True, False, {})


def test_env_truncates_at_time_limit() -> None:
    env = GridWorld().make(max_episode_steps=3)
    env.reset()
    out = [env.step(LEFT) for _ in range(3)]  # border: stays on the start cell
    assert [o[:4] for o in out] == [
        (10, -0.01, False, False),
        (10, -0.01, False, False),
        (10, -0.01, False, True),
    ]
    assert env.reset()[0] == 10
    assert env.step(UP)[3] is False  # the counter restarts on reset


def test_env_rejects_bad_action_and_renders() -> None:
    env = GridWorldEnv(GridWorld(), render_mode="ansi")
    env.reset()
    with pytest.raises(ValueError, match="invalid action"):
        env.step(4)
    assert env.render() == ".....\n.....\n@TTTG"


def test_nothing_registered() -> None:
    assert not any("gridworld" in str(spec.entry_point) for spec in gym.registry.values())


# --- value iteration -------------------------------------------------------------------


def test_value_iteration_default_map_by_hand() -> None:
    v, policy = value_iteration(GridWorld(), 0.95)
    assert v[9] == pytest.approx(1.0)  # Down into G: +1 at once
    assert v[4] == pytest.approx(0.94)  # -0.01 + 0.95 * 1
    assert v[8] == pytest.approx(0.94)
    assert v[7] == pytest.approx(0.883)  # -0.01 + 0.95 * 0.94
    assert v[6] == pytest.approx(0.82885)
    assert v[5] == pytest.approx(0.7774075)
    assert v[10] == pytest.approx(0.728537125)  # Up then along the middle row
    assert v[11:].tolist() == [0.0, 0.0, 0.0, 0.0]
    # ties (e.g. cell 3: Down or Right) go to the lower index, Down
    expected = [DOWN] * 5 + [RIGHT] * 4 + [DOWN] + [UP] + [UP] * 4
    assert policy.tolist() == expected


def test_policy_arrows() -> None:
    env = GridWorld()
    _, policy = value_iteration(env, 0.95)
    assert env.draw(policy) == "↓↓↓↓↓\n→→→→↓\n↑TTTG"
    assert env.draw() == ".....\n.....\nSTTTG"


def test_optimal_return_default_map() -> None:
    # six steps: Up, Right x4, Down -> five step rewards then the goal
    assert optimal_return(GridWorld(), 0.95) == pytest.approx(5 * -0.01 + 1.0)


# --- another map -----------------------------------------------------------------------

TWO_GOALS = ("S.G", ".TG")  # cells: 0 S, 1 ., 2 G / 3 ., 4 T, 5 G


def test_two_goal_map() -> None:
    env = GridWorld(layout=TWO_GOALS)
    assert (env.n_states, env.feature_dim, env.start) == (6, 6, 0)
    assert env.terminal_mask.tolist() == [False, False, True, False, True, True]
    assert env.nonterminal_states.tolist() == [0, 1, 3]
    assert step(env, 1, RIGHT) == (2, 1.0, True)
    assert step(env, 1, DOWN) == (4, -1.0, True)
    assert step(env, 3, DOWN) == pytest.approx((3, -0.01, False))
    assert step(env, 3, RIGHT) == (4, -1.0, True)
    v, policy = value_iteration(env, 0.95)
    assert v[[0, 1, 3]] == pytest.approx([0.94, 1.0, 0.883])
    assert policy[[0, 1, 3]].tolist() == [RIGHT, RIGHT, UP]
    assert env.draw(policy) == "→→G\n↑TG"
    assert optimal_return(env, 0.95) == pytest.approx(0.99)
    g = env.make()
    assert g.reset()[0] == 0
    assert g.step(RIGHT)[:3] == (1, -0.01, False)
    assert g.step(RIGHT)[:3] == (2, 1.0, True)
