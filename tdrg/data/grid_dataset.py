"""The paper's Grid World dataset: every non-terminal cell paired with every action."""

from __future__ import annotations

import numpy as np

from tdrg.data.transitions import Transitions
from tdrg.envs.gridworld import GridWorld


def grid_dataset(env: GridWorld) -> Transitions:
    """Non-terminal cells × actions from the tabular model, cell-major then action order.

    Default map: 11 cells × 4 actions = 44 rows. `terminated` marks s' terminal; no
    truncation; one episode (index 0).
    """
    cells = np.repeat(env.nonterminal_states, env.n_actions)
    actions = np.tile(np.arange(env.n_actions, dtype=np.int64), len(env.nonterminal_states))
    nxt = env.next_state_table[cells, actions]
    n = len(cells)
    return Transitions(
        states=env.as_states(cells),
        actions=actions,
        rewards=env.reward_table[cells, actions].astype(np.float64),
        next_states=env.as_states(nxt),
        terminated=env.terminal_mask[nxt].copy(),
        truncated=np.zeros(n, dtype=bool),
        episodes=np.zeros(n, dtype=np.int64),
    )


def slip_dataset(env: GridWorld, samples: int, seed: int) -> Transitions:
    """Grid World with slip: `samples` sampled next states per (non-terminal cell, action),
    cell-major, then action, then sample, drawn with `seed` (the empirical model of the MDP)."""
    cells = np.repeat(env.nonterminal_states, env.n_actions * samples)
    per_cell = np.repeat(np.arange(env.n_actions, dtype=np.int64), samples)
    actions = np.tile(per_cell, len(env.nonterminal_states))
    states = env.as_states(cells)
    nxt, rew, term = env.sample(states, actions, np.random.default_rng(seed))
    n = len(cells)
    return Transitions(
        states=states,
        actions=actions,
        rewards=rew,
        next_states=nxt,
        terminated=term,
        truncated=np.zeros(n, dtype=bool),
        episodes=np.zeros(n, dtype=np.int64),
    )
