"""Baird's star dataset: the behaviour distribution's expected update as 49 equal-weight rows."""

from __future__ import annotations

import numpy as np

from tdrg.data.transitions import Transitions
from tdrg.envs.baird import DASHED, N_STATES, OUTER, SOLID


def baird_dataset() -> Transitions:
    """Every state (uniform, 1/7) with dashed to each outer state (6/7 · 1/6) and solid to the
    seventh (1/7): each of the 7 × 7 rows has probability 1/49, so the full-batch mean over the
    rows is the expected update under the behaviour policy."""
    per_state = OUTER + 1
    states = np.repeat(np.arange(N_STATES), per_state)
    actions = np.tile(np.array([DASHED] * OUTER + [SOLID]), N_STATES)
    nxt = np.tile(np.arange(OUTER + 1), N_STATES)  # 0..5 after dashed, the seventh after solid
    n = len(states)
    return Transitions(
        states=np.asarray(states, dtype=np.float64).reshape(-1, 1),
        actions=np.asarray(actions, dtype=np.int64),
        rewards=np.zeros(n),
        next_states=np.asarray(nxt, dtype=np.float64).reshape(-1, 1),
        terminated=np.zeros(n, dtype=bool),
        truncated=np.zeros(n, dtype=bool),
        episodes=np.zeros(n, dtype=np.int64),
    )
