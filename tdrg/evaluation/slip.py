"""Grid World with slip: the greedy policy's success rate over many stochastic rollouts, beside
the optimal policy's (value iteration on the known model), from the start cell."""

from __future__ import annotations

from typing import Any

import numpy as np
from torch import nn

from tdrg.envs.gridworld import GridWorld, value_iteration
from tdrg.evaluation.measurements import Measurement, Outputs, Point
from tdrg.evaluation.rollout import greedy_actions

SEED = 20220101
"""Seed of the slip draws: every run's policy meets the same slips."""


def slip_success(world: GridWorld, policy: np.ndarray, episodes: int, horizon: int) -> float:
    """Share of `episodes` from the start that reach a goal within `horizon` under the slip,
    acting by `policy` (an action per cell)."""
    rng = np.random.default_rng(SEED)
    cells = np.full(episodes, world.start, dtype=np.int64)
    running = np.ones(episodes, dtype=bool)
    for _ in range(horizon):
        idx = np.flatnonzero(running)
        if not len(idx):
            break
        nxt, _, term = world.sample(world.as_states(cells[idx]), policy[cells[idx]], rng)
        cells[idx] = nxt[:, 0].astype(np.int64)
        running[idx] = ~term
    return float(np.mean(np.isin(cells, world.layout.goals)))


class SlipRollouts(Measurement):
    """At the end: `slip_success_rate` of the greedy policy over `episodes` stochastic
    episodes, `slip_success_optimal` of the optimal one, and their gap (optimal − greedy)."""

    def __init__(self, world: GridWorld, gamma: float, episodes: int, horizon: int) -> None:
        self.world, self.gamma, self.episodes, self.horizon = world, gamma, episodes, horizon

    def final(self, net: nn.Module, point: Point) -> Outputs:
        cells = self.world.as_states(np.arange(self.world.n_states))
        greedy = greedy_actions(net, self.world, cells)
        _, optimal = value_iteration(self.world, self.gamma)
        ours = slip_success(self.world, greedy, self.episodes, self.horizon)
        best = slip_success(self.world, optimal, self.episodes, self.horizon)
        metrics: dict[str, Any] = {
            "slip_success_rate": ours,
            "slip_success_optimal": best,
            "slip_success_gap": best - ours,
        }
        return Outputs(metrics=metrics)
