"""Baird's star counterexample (Baird 1995; Sutton & Barto 2018, §11.2) as a `PaperEnv`.

Seven states: six outer ones (0..5) and the seventh (6). Action 0 (dashed) goes to one of the
six outer states uniformly, action 1 (solid) to the seventh; every reward is 0, nothing ends.
The behaviour policy takes dashed with probability 6/7, the target policy always solid, so the
true value of every state and action is 0. The classic linear features (Sutton & Barto's
figure, 1-based there): outer state i is 2·w_i + w_8, the seventh w_7 + 2·w_8.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

N_STATES = 7
OUTER = 6
DASHED, SOLID = 0, 1
BEHAVIOUR_DASHED = 6 / 7
"""Behaviour probability of the dashed action (solid: 1/7)."""


def classic_features() -> np.ndarray:
    """(7, 8) float32: outer state i is 2·e_i + e_8, the seventh e_7 + 2·e_8."""
    phi = np.zeros((N_STATES, 8), dtype=np.float32)
    phi[np.arange(OUTER), np.arange(OUTER)] = 2.0
    phi[:OUTER, 7] = 1.0
    phi[OUTER, 6], phi[OUTER, 7] = 1.0, 2.0
    return phi


class Baird:
    """Baird's star: offline only (the dataset is the behaviour's expected update)."""

    name = "baird"
    n_actions = 2
    n_states = N_STATES
    state_dim = 1
    default_gamma = 0.99
    step_reward = 0.0
    horizon = 20
    objective = "survival"
    """Nothing terminates: every greedy episode runs the whole horizon."""
    regimes = False
    """The paper's policy regimes (a threshold r_s / (1 - gamma) on V) say nothing here: every
    reward is 0 and nothing ends, so a run gets no regime label (`regime n/a`)."""

    def __init__(self, encoding: str = "features") -> None:
        if encoding not in ("features", "onehot"):
            raise ValueError(f"Baird's star has encodings features | onehot, not {encoding!r}")
        self.encoding = encoding
        self._table = classic_features() if encoding == "features" else np.eye(7, dtype=np.float32)
        self.feature_dim = self._table.shape[1]
        self.linear_features = encoding == "features"
        """Whether `features` are the given features a linear Q is defined on (model=linear)."""

    def cells(self, states: np.ndarray) -> np.ndarray:
        """State rows as indices 0..6 (ValueError for anything else)."""
        s = np.asarray(states, dtype=np.float64).reshape(-1)
        idx = s.astype(np.int64)
        if np.any(idx != s) or np.any((idx < 0) | (idx >= N_STATES)):
            raise ValueError("Baird states are the indices 0..6")
        return idx

    def features(self, states: np.ndarray) -> np.ndarray:
        return self._table[self.cells(states)]

    def target_policy(self, states: np.ndarray) -> np.ndarray:
        """The target policy's action in each state: solid (the bootstrap uses Q(s', solid))."""
        return np.full(len(self.cells(states)), SOLID, dtype=np.int64)

    def simulate(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A deterministic stand-in for evaluation rollouts: dashed goes to the next outer
        state in turn (the dataset holds all six), solid to the seventh."""
        s = self.cells(states)
        a = np.asarray(actions).reshape(-1)
        nxt = np.where(a == SOLID, OUTER, (s + 1) % OUTER)
        n = len(s)
        return nxt.astype(np.float64).reshape(-1, 1), np.zeros(n), np.zeros(n, dtype=bool)

    def make(self) -> gym.Env:
        raise ValueError("env=baird is offline only (setting=offline)")

    def eval_starts(self, n_episodes: int, seed: int) -> np.ndarray:
        """Starts spread over the seven states in turn (the episodes are all worth 0)."""
        return (np.arange(n_episodes) % N_STATES).astype(np.float64).reshape(-1, 1)

    def success(
        self, final_states: np.ndarray, terminated: np.ndarray, lengths: np.ndarray, horizon: int
    ) -> np.ndarray:
        """Survival: an episode succeeds when it runs the horizon (always, here)."""
        return ~np.asarray(terminated, dtype=bool)
