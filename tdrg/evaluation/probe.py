"""The paper's Cart Pole probe: values at the ends of random-play episodes vs r_s / (1 − γ).

The paper counts, "in 100 random play sequence data", the episodes whose pre-terminal and
terminal values exceed the threshold. Its Cart Pole training set is exactly 100 random-play
episodes, so the default source is the run's own dataset (`dataset_probe`); `terminal_probe`
counts on fresh, unseen episodes instead (`probe.episodes=fresh`).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from tdrg.data.random_play import random_play
from tdrg.data.transitions import DistinctStates
from tdrg.envs.base import PaperEnv
from tdrg.evaluation.regimes import threshold
from tdrg.evaluation.rollout import q_values

PROBE_SEED = 12345
"""Not the dataset's seed (100), so the probe episodes are unseen."""


def _count(
    net: nn.Module,
    env: PaperEnv,
    pre: np.ndarray,
    term: np.ndarray,
    gamma: float | None,
    device: torch.device | str | None,
) -> dict[str, int]:
    c = threshold(env.step_reward, env.default_gamma if gamma is None else gamma)
    v_pre = q_values(net, env, pre, device).max(axis=1)
    v_term = q_values(net, env, term, device).max(axis=1)
    return {
        "pre_terminal_above": int(np.sum(v_pre > c)),
        "terminal_above": int(np.sum(v_term > c)),
        "episodes": int(len(pre)),
    }


def terminal_probe(
    net: nn.Module,
    env: PaperEnv,
    episodes: int = 100,
    seed: int = PROBE_SEED,
    device: torch.device | str | None = None,
    gamma: float | None = None,
) -> dict[str, int]:
    """Count fresh episodes whose pre-terminal / terminal state has V = max Q above c.

    Each random-play episode ends in one terminated transition: its state is the last
    non-terminal state, its next state the terminal one. γ defaults to the env's.
    """
    data = random_play(env.name, seed, episodes)
    last = np.flatnonzero(data.terminated)
    return _count(net, env, data.states[last], data.next_states[last], gamma, device)


def dataset_probe(
    net: nn.Module,
    env: PaperEnv,
    data: DistinctStates,
    device: torch.device | str | None = None,
    gamma: float | None = None,
) -> dict[str, int]:
    """The same counts over the episodes of a run's own data, one per terminated transition.

    A random-play dataset ends each episode in exactly one terminated transition (Cart Pole:
    100 of them); a replay buffer holds one per finished behaviour episode it still contains.
    """
    last = np.flatnonzero(np.asarray(data.terminated, dtype=bool))
    pre = data.states[data.s_idx[last]]
    term = data.states[data.next_idx[last]]
    return _count(net, env, pre, term, gamma, device)
