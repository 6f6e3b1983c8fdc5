"""Grid World from a text map: the paper's deterministic cliff walk and any other layout.

Map characters: `.` empty, `S` the start (exactly one), `T` a trap, `G` a goal (at least one).
Traps and goals are terminal. Actions Up, Down, Left, Right = 0..3; moving into the border
stays put. Entering a goal pays `goal_reward`, entering a trap `trap_reward`, any other move
`step_reward`. A state is the cell index (row-major) as a float64 row of shape (1,).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

DEFAULT_LAYOUT: tuple[str, ...] = (".....", ".....", "STTTG")
"""The 3×5 cliff map: start bottom-left, three traps, goal bottom-right (see the spec)."""

ACTION_NAMES: tuple[str, ...] = ("Up", "Down", "Left", "Right")
ARROWS: tuple[str, ...] = ("↑", "↓", "←", "→")
_MOVES: tuple[tuple[int, int], ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))  # (d_row, d_col)
_ALLOWED = ".STG"


@dataclass(frozen=True)
class Layout:
    """A parsed map; every cell is a row-major index `row * width + col`."""

    rows: tuple[str, ...]
    height: int
    width: int
    start: int
    traps: tuple[int, ...]
    goals: tuple[int, ...]

    @property
    def n_cells(self) -> int:
        return self.height * self.width

    @property
    def cells(self) -> tuple[int, ...]:
        """All cell indices, row-major."""
        return tuple(range(self.n_cells))

    @property
    def terminals(self) -> tuple[int, ...]:
        """Traps and goals, sorted."""
        return tuple(sorted(self.traps + self.goals))

    @property
    def nonterminal(self) -> tuple[int, ...]:
        """Every cell that is neither a trap nor a goal (the start included), row-major."""
        ends = set(self.terminals)
        return tuple(c for c in self.cells if c not in ends)

    def index(self, row: int, col: int) -> int:
        """Cell index of (row, col)."""
        return row * self.width + col

    def coords(self, cell: int) -> tuple[int, int]:
        """(row, col) of a cell index."""
        return divmod(cell, self.width)


def parse_layout(rows: Sequence[str] | str) -> Layout:
    """Parse a text map (rows of `.STG`, or one newline-separated string); ValueError if bad."""
    if isinstance(rows, str):
        rows = [line.strip() for line in rows.strip().splitlines()]
    rows = tuple(rows)
    if not rows or all(len(r) == 0 for r in rows):
        raise ValueError("empty map: no cells")
    width = len(rows[0])
    for i, r in enumerate(rows):
        if len(r) != width:
            raise ValueError(f"ragged map: row {i} has length {len(r)}, row 0 has {width}")
    for i, r in enumerate(rows):
        for j, ch in enumerate(r):
            if ch not in _ALLOWED:
                raise ValueError(
                    f"unknown character {ch!r} at row {i}, column {j} (allowed: . S T G)"
                )
    flat = "".join(rows)
    starts = [k for k, ch in enumerate(flat) if ch == "S"]
    if len(starts) != 1:
        raise ValueError(f"map needs exactly one start 'S', found {len(starts)}")
    goals = tuple(k for k, ch in enumerate(flat) if ch == "G")
    if not goals:
        raise ValueError("map needs at least one goal 'G', found none")
    traps = tuple(k for k, ch in enumerate(flat) if ch == "T")
    return Layout(
        rows=rows, height=len(rows), width=width, start=starts[0], traps=traps, goals=goals
    )


def layout_from_param(raw: str) -> Layout:
    """The map of a run from its `env.layout` MLflow param (`str` of the list of rows, as
    `config.flatten` writes it); ValueError if it is not a map."""
    import ast

    try:
        rows = ast.literal_eval(raw)
    except (ValueError, SyntaxError):
        rows = raw.strip("[]").replace("'", "").replace('"', "").split(",")
    if isinstance(rows, str):
        rows = [rows]
    return parse_layout([str(r).strip() for r in rows])


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class GridWorld:
    """The paper's Grid World as a `PaperEnv`: batched tabular model plus a gymnasium env."""

    name = "gridworld"
    n_actions = 4
    state_dim = 1
    horizon = 100
    """A cap: the default map's optimal episode takes 6 steps."""
    objective = "goal"

    def __init__(
        self,
        layout: Sequence[str] | str | Layout = DEFAULT_LAYOUT,
        encoding: str = "onehot",
        gamma: float = 0.95,
        step_reward: float = -0.01,
        goal_reward: float = 1.0,
        trap_reward: float = -1.0,
        slip: float = 0.0,
    ) -> None:
        if encoding not in ("onehot", "coords"):
            raise ValueError(f"unknown encoding {encoding!r} (expected 'onehot' or 'coords')")
        if not 0.0 <= slip < 1.0:
            raise ValueError(f"slip must be in [0, 1), got {slip}")
        self.slip = float(slip)
        """With this probability the action is replaced by a uniformly random one (0: the
        paper's deterministic world). `simulate` stays the intended move; `sample` slips."""
        self.layout = layout if isinstance(layout, Layout) else parse_layout(layout)
        self.encoding = encoding
        self.default_gamma = float(gamma)
        self.step_reward = float(step_reward)
        self.goal_reward = float(goal_reward)
        self.trap_reward = float(trap_reward)
        self.feature_dim = self.layout.n_cells if encoding == "onehot" else 2
        self._build_tables()

    def _build_tables(self) -> None:
        """Tabulate f(s, a) and r(s, a); terminal cells stay put with reward 0."""
        lay = self.layout
        n = lay.n_cells
        terminal = np.zeros(n, dtype=bool)
        terminal[list(lay.terminals)] = True
        cell_reward = np.full(n, self.step_reward)
        cell_reward[list(lay.traps)] = self.trap_reward
        cell_reward[list(lay.goals)] = self.goal_reward
        nxt = np.empty((n, self.n_actions), dtype=np.int64)
        rew = np.empty((n, self.n_actions), dtype=np.float64)
        for s in range(n):
            r, c = lay.coords(s)
            for a, (dr, dc) in enumerate(_MOVES):
                if terminal[s]:
                    nxt[s, a], rew[s, a] = s, 0.0
                    continue
                nr, nc = r + dr, c + dc
                s2 = lay.index(nr, nc) if 0 <= nr < lay.height and 0 <= nc < lay.width else s
                nxt[s, a], rew[s, a] = s2, cell_reward[s2]
        self._terminal = _readonly(terminal)
        self._next = _readonly(nxt)
        self._reward = _readonly(rew)

    # --- tabular model -------------------------------------------------------------------

    @property
    def n_states(self) -> int:
        return self.layout.n_cells

    @property
    def start(self) -> int:
        return self.layout.start

    @property
    def terminal_mask(self) -> np.ndarray:
        """(n_states,) bool: traps and goals."""
        return self._terminal

    @property
    def next_state_table(self) -> np.ndarray:
        """(n_states, 4) int64: f(s, a); a terminal cell maps to itself."""
        return self._next

    @property
    def reward_table(self) -> np.ndarray:
        """(n_states, 4) float64: r(s, a); 0 from a terminal cell."""
        return self._reward

    @property
    def nonterminal_states(self) -> np.ndarray:
        """(K,) int64 cell indices that are neither trap nor goal, ascending."""
        return np.flatnonzero(~self._terminal).astype(np.int64)

    def as_states(self, cells: np.ndarray | Sequence[int]) -> np.ndarray:
        """Cell indices → (M, 1) float64 state rows."""
        return np.asarray(cells, dtype=np.float64).reshape(-1, 1)

    def _cells(self, states: np.ndarray) -> np.ndarray:
        """(M, 1) or (M,) float states → (M,) int64 cells, checked to be valid."""
        s = np.asarray(states, dtype=np.float64).reshape(-1)
        cells = s.astype(np.int64)
        if np.any(cells != s) or np.any((cells < 0) | (cells >= self.n_states)):
            raise ValueError(f"states must be integer cell indices in [0, {self.n_states})")
        return cells

    # --- PaperEnv ------------------------------------------------------------------------

    def features(self, states: np.ndarray) -> np.ndarray:
        """One-hot over cells (H·W) or (row, col) scaled to [0, 1] (2), float32."""
        cells = self._cells(states)
        if self.encoding == "onehot":
            out = np.zeros((len(cells), self.n_states), dtype=np.float32)
            out[np.arange(len(cells)), cells] = 1.0
            return out
        rows, cols = np.divmod(cells, self.layout.width)
        h = max(self.layout.height - 1, 1)  # a single row/column maps to 0
        w = max(self.layout.width - 1, 1)
        return np.stack([rows / h, cols / w], axis=1).astype(np.float32)

    def simulate(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Batched step: ((M, 1) next states, (M,) rewards, (M,) terminated = s' terminal)."""
        cells = self._cells(states)
        acts = np.asarray(actions).reshape(-1).astype(np.int64)
        if acts.shape != cells.shape:
            raise ValueError(f"got {len(cells)} states but {len(acts)} actions")
        if np.any((acts < 0) | (acts >= self.n_actions)):
            raise ValueError("actions must be in 0..3 (Up, Down, Left, Right)")
        nxt = self._next[cells, acts]
        return self.as_states(nxt), self._reward[cells, acts].copy(), self._terminal[nxt].copy()

    def sample(
        self, states: np.ndarray, actions: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`simulate` after the slip: each action is replaced by a uniform one with prob. slip."""
        acts = np.asarray(actions).reshape(-1).astype(np.int64)
        slipped = rng.random(len(acts)) < self.slip
        random = rng.integers(0, self.n_actions, len(acts))
        return self.simulate(states, np.where(slipped, random, acts))

    def backup(self, v: np.ndarray, gamma: float) -> np.ndarray:
        """(n_states, 4) E[r + γ v(s')] under the slip: (1 − p)·the intended move + p·the
        mean over all four (exactly r + γ v(f(s, a)) at slip 0)."""
        q = self._reward + gamma * v[self._next]
        if self.slip == 0.0:
            return q
        return (1.0 - self.slip) * q + self.slip * q.mean(axis=1, keepdims=True)

    def eval_starts(self, n_episodes: int, seed: int) -> np.ndarray:
        """Its start cell every time (the model is deterministic)."""
        return np.full((n_episodes, 1), float(self.start), dtype=np.float64)

    def success(
        self, final_states: np.ndarray, terminated: np.ndarray, lengths: np.ndarray, horizon: int
    ) -> np.ndarray:
        """Ended in a goal cell (a trap is a failure)."""
        cells = final_states[:, 0].astype(np.int64)
        return terminated & np.isin(cells, self.layout.goals)

    def make(self, max_episode_steps: int = 100) -> GridWorldEnv:
        """A fresh gymnasium env on this map (not registered globally)."""
        return GridWorldEnv(self, max_episode_steps=max_episode_steps)

    def draw(self, actions: np.ndarray | None = None) -> str:
        """The map as text; with per-cell actions, non-terminal cells show arrows instead."""
        flat = list("".join(self.layout.rows))
        if actions is not None:
            for s in self.nonterminal_states:
                flat[s] = ARROWS[int(actions[s])]
        w = self.layout.width
        return "\n".join("".join(flat[i : i + w]) for i in range(0, len(flat), w))


class GridWorldEnv(gym.Env[int, int]):
    """Gymnasium view of a `GridWorld`: observation = cell index, time limit → truncated."""

    metadata = {"render_modes": ["ansi"]}

    def __init__(
        self, world: GridWorld, max_episode_steps: int = 100, render_mode: str | None = None
    ) -> None:
        if render_mode not in (None, "ansi"):
            raise ValueError(f"unknown render_mode {render_mode!r} (only 'ansi')")
        self.world = world
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        self.action_space = gym.spaces.Discrete(world.n_actions)
        self.observation_space = gym.spaces.Discrete(world.n_states)
        self._cell = world.start
        self._steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[int, dict[str, Any]]:
        """Back to the start cell (deterministic; the seed only seeds `np_random`)."""
        super().reset(seed=seed)
        self._cell = self.world.start
        self._steps = 0
        return self._cell, {}

    def step(self, action: int) -> tuple[int, float, bool, bool, dict[str, Any]]:
        """Apply the tabular model; truncated once `max_episode_steps` steps end non-terminal."""
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r}")
        a = int(action)
        reward = float(self.world.reward_table[self._cell, a])
        self._cell = int(self.world.next_state_table[self._cell, a])
        self._steps += 1
        terminated = bool(self.world.terminal_mask[self._cell])
        truncated = not terminated and self._steps >= self.max_episode_steps
        return self._cell, reward, terminated, truncated, {}

    def render(self) -> str | None:
        """ANSI: the map with the agent's cell drawn as `@`."""
        if self.render_mode != "ansi":
            return None
        flat = list("".join(self.world.layout.rows))
        flat[self._cell] = "@"
        w = self.world.layout.width
        return "\n".join("".join(flat[i : i + w]) for i in range(0, len(flat), w))


def solve(
    backup: Callable[[np.ndarray], np.ndarray],
    terminal: np.ndarray,
    tol: float = 1e-12,
    max_iter: int = 100_000,
) -> tuple[np.ndarray, np.ndarray]:
    """Value iteration on any model given by its backup V -> Q (cells × actions): V (terminal
    cells 0: episodes end there) and the greedy action per cell.

    Ties go to the lowest action index (Up, Down, Left, Right); terminal cells get action 0.
    """
    v = np.zeros(terminal.shape[0])
    for _ in range(max_iter):
        v_new = np.where(terminal, 0.0, backup(v).max(axis=1))
        done = np.max(np.abs(v_new - v)) < tol
        v = v_new
        if done:
            break
    else:
        raise RuntimeError(f"value iteration did not converge in {max_iter} sweeps")
    q = backup(v)
    near = q >= q.max(axis=1, keepdims=True) - 1e-9 * max(1.0, float(np.abs(q).max()))
    return v, np.where(terminal, 0, np.argmax(near, axis=1)).astype(np.int64)


def value_iteration(
    env: GridWorld, gamma: float, tol: float = 1e-12, max_iter: int = 100_000
) -> tuple[np.ndarray, np.ndarray]:
    """V* and the greedy optimal action per cell, by the expected backup (`GridWorld.backup`:
    exact under the slip; none at slip 0). Ties as `solve`'s."""
    return solve(lambda v: env.backup(v, gamma), env.terminal_mask, tol, max_iter)


def optimal_return(env: GridWorld, gamma: float, max_steps: int = 100) -> float:
    """Undiscounted paper-reward return of the γ-optimal policy from the start (≤ max_steps)."""
    _, policy = value_iteration(env, gamma)
    cell, total = env.start, 0.0
    for _ in range(max_steps):
        a = policy[cell]
        total += float(env.reward_table[cell, a])
        cell = int(env.next_state_table[cell, a])
        if env.terminal_mask[cell]:
            break
    return total
