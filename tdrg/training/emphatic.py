"""The emphasis of expected emphatic TD on a dataset: the followon weighting of its rows.

For a fixed target policy π the followon f over (state, action) pairs solves f = d + γ P_πᵀ f
(interest 1): d is the pairs' share of the rows, P_π takes (s, a) to (s', π(s')) by the rows'
empirical next states. A row's emphasis is M = f / d at its pair, so E[M δ φ] over the rows
is Σ f δ̄ φ, the expected ETD(0) update whose key matrix is positive definite for any
features (Sutton, Mahmood & White 2016, §4): it converges where off-policy TD diverges.
"""

from __future__ import annotations

import numpy as np

from tdrg.data.transitions import DistinctStates


def row_emphasis(
    data: DistinctStates, target_actions: np.ndarray, gamma: float, mask: np.ndarray | None
) -> np.ndarray:
    """(N,) the emphasis M of each row of `data`; `target_actions` (U,): π's action at each
    distinct state; `mask` (N,): 1 where s' continues, 0 at a terminal one (None: all go on)."""
    n = len(data.s_idx)
    n_actions = int(max(data.actions.max(), target_actions.max())) + 1
    pair = data.s_idx * n_actions + data.actions
    nxt = data.next_idx * n_actions + target_actions[data.next_idx]
    keys, inv = np.unique(np.concatenate([pair, nxt]), return_inverse=True)
    rows, to = inv[:n], inv[n:]
    m = len(keys)
    d = np.bincount(rows, minlength=m) / n
    go = np.ones(n) if mask is None else np.asarray(mask, dtype=np.float64)
    counts = np.bincount(rows, minlength=m).astype(np.float64)
    p = np.zeros((m, m))
    np.add.at(p, (rows, to), go / counts[rows])  # P_π[(s, a), (s', π(s'))], row-stochastic
    f = np.linalg.solve(np.eye(m) - gamma * p.T, d)
    return f[rows] / d[rows]
