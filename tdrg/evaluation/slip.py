"""Grid World with slip: the greedy policy's success rate over many stochastic rollouts, beside
the optimal policy's (value iteration on the known model), from the start cell."""

from __future__ import annotations

from typing import Any

import numpy as np
from torch import nn

from tdrg.data.transitions import Transitions
from tdrg.envs.gridworld import GridWorld, solve, value_iteration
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


def model_optimal(
    world: GridWorld, data: Transitions, gamma: float, tol: float = 1e-12, max_iter: int = 100_000
) -> np.ndarray:
    """The optimal policy of the model a dataset draws (each (cell, action): its draws' mean
    reward and next-cell shares; terminal cells 0), by value iteration: what TD trained on a
    finite slip dataset can at best find, which may fall short of the true MDP's optimum. Ties
    go to the lowest action index (`solve`, as for V*)."""
    n, k = world.n_states, world.n_actions
    s, s2 = world._cells(data.states), world._cells(data.next_states)
    a = np.asarray(data.actions, dtype=np.int64)
    draws, reward, moves = np.zeros((n, k)), np.zeros((n, k)), np.zeros((n, k, n))
    np.add.at(draws, (s, a), 1.0)
    np.add.at(reward, (s, a), np.asarray(data.rewards, dtype=np.float64))
    np.add.at(moves, (s, a, s2), 1.0)
    per = np.maximum(draws, 1.0)
    r, p = reward / per, moves / per[..., None]
    return solve(lambda v: r + gamma * (p @ v), world.terminal_mask, tol, max_iter)[1]


class SlipRollouts(Measurement):
    """At the end: `slip_success_rate` of the greedy policy over `episodes` stochastic
    episodes, `slip_success_optimal` of the true MDP's optimal one and their gap (optimal −
    greedy), and, given the training dataset, `slip_success_model` of the optimal policy of the
    model that dataset draws and `slip_success_model_gap` (model-optimal − greedy)."""

    def __init__(
        self,
        world: GridWorld,
        gamma: float,
        episodes: int,
        horizon: int,
        data: Transitions | None = None,
    ) -> None:
        self.world, self.gamma, self.episodes, self.horizon = world, gamma, episodes, horizon
        self.data = data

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
        if self.data is not None:
            mine = model_optimal(self.world, self.data, self.gamma)
            model = slip_success(self.world, mine, self.episodes, self.horizon)
            metrics.update({"slip_success_model": model, "slip_success_model_gap": model - ours})
        return Outputs(metrics=metrics)
