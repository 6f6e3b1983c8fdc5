"""The paper's Cart Pole probe: fresh random-play episodes, values at their ends vs 1/(1 − γ)."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from tdrg.data.random_play import random_play
from tdrg.envs.base import PaperEnv
from tdrg.regimes import threshold
from tdrg.rollout import q_values

PROBE_SEED = 12345
"""Not the dataset's seed (100), so the probe episodes are unseen."""


def terminal_probe(
    net: nn.Module,
    env: PaperEnv,
    episodes: int = 100,
    seed: int = PROBE_SEED,
    device: torch.device | str | None = None,
    gamma: float | None = None,
) -> dict[str, int]:
    """Count episodes whose pre-terminal / terminal state has V = max Q above r_s / (1 − γ).

    Each random-play episode ends in one terminated transition: its state is the last
    non-terminal state, its next state the terminal one. γ defaults to the env's.
    """
    data = random_play(env.name, seed, episodes)
    last = np.flatnonzero(data.terminated)
    c = threshold(env.step_reward, env.default_gamma if gamma is None else gamma)
    v_pre = q_values(net, env, data.states[last], device).max(axis=1)
    v_term = q_values(net, env, data.next_states[last], device).max(axis=1)
    return {
        "pre_terminal_above": int(np.sum(v_pre > c)),
        "terminal_above": int(np.sum(v_term > c)),
        "episodes": int(len(last)),
    }
