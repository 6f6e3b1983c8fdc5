"""Transitions (s, a, r, s', terminated, truncated) and their distinct-state form."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Transitions:
    """Off-policy samples, one row each, states as float64 rows (see `PaperEnv`)."""

    states: np.ndarray  # (N, state_dim) float64
    actions: np.ndarray  # (N,) int64
    rewards: np.ndarray  # (N,) float64, the paper's rewards
    next_states: np.ndarray  # (N, state_dim) float64
    terminated: np.ndarray  # (N,) bool: s' is terminal
    truncated: np.ndarray  # (N,) bool: the episode was cut here (time limit), s' not terminal
    episodes: np.ndarray  # (N,) int64: episode index of each sample (0 for Grid World)

    def __len__(self) -> int:
        return len(self.actions)

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields as a name → array dict (for caching)."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


@dataclass(frozen=True)
class DistinctStates:
    """The same samples indexed into the U distinct states they touch.

    One forward pass over `states` (U rows) gives Q for every s and s' of the dataset, so a
    full-batch step needs U rows instead of 2N (Grid World: 15 instead of 88).
    """

    states: np.ndarray  # (U, state_dim) float64, distinct rows
    s_idx: np.ndarray  # (N,) int64 into states
    next_idx: np.ndarray  # (N,) int64 into states
    actions: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray


def distinct(t: Transitions) -> DistinctStates:
    """Index the samples' s and s' into their distinct rows (exact, bitwise equality)."""
    both = np.concatenate([t.states, t.next_states], axis=0)
    uniq, inverse = np.unique(both, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    n = len(t)
    return DistinctStates(
        states=uniq,
        s_idx=inverse[:n].astype(np.int64),
        next_idx=inverse[n:].astype(np.int64),
        actions=t.actions,
        rewards=t.rewards,
        terminated=t.terminated,
        truncated=t.truncated,
    )
