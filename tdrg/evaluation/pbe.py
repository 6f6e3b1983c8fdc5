"""The projected Bellman error of a linear Q on its dataset (Sutton & Barto 2018, eq. 11.27):
what gradient-TD descends, beside the value error it need not bring down with it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from torch import nn

from tdrg.data.transitions import Transitions
from tdrg.evaluation.measurements import Measurement, Outputs, Point
from tdrg.evaluation.rollout import q_values


def pair_features(x: np.ndarray, actions: np.ndarray, n_actions: int) -> np.ndarray:
    """(N, F·A): each row's state features x (N, F) in its action's block (Q = φ(s, a)ᵀθ)."""
    n, f = x.shape
    phi = np.zeros((n, f * n_actions))
    for a in range(n_actions):
        rows = actions == a
        phi[rows, a * f : (a + 1) * f] = x[rows]
    return phi


class ProjectedBellmanError(Measurement):
    """`pbe` = √PBE at every point, PBE = E[δφ]ᵀ E[φφᵀ]⁺ E[δφ] over the dataset's rows, with
    δ = r + γ·Q(s', π(s')) − Q(s, a) under the env's target policy (the d-weighted norm of the
    Bellman error projected on the features' span); at the end `final_pbe`, `pbe_fall` (final
    over the first point's) and `ve_over_pbe` (the RMS value error against `true_q` over
    √PBE: a value error that stays while the PBE falls)."""

    def __init__(
        self, env: Any, data: Transitions, gamma: float, terminal: str, true_q: np.ndarray
    ) -> None:
        self.env, self.gamma, self.true_q = env, gamma, np.asarray(true_q, dtype=np.float64)
        self.states = np.asarray(data.states, dtype=np.float64)
        self.next_states = np.asarray(data.next_states, dtype=np.float64)
        self.actions = np.asarray(data.actions, dtype=np.int64)
        self.next_actions = np.asarray(env.target_policy(self.next_states), dtype=np.int64)
        self.rewards = np.asarray(data.rewards, dtype=np.float64)
        self.go = 1.0 - np.asarray(data.terminated, dtype=np.float64) * (terminal == "mask")
        self.phi = pair_features(env.features(self.states), self.actions, env.n_actions)
        self.c_pinv = np.linalg.pinv(self.phi.T @ self.phi / len(self.phi))
        self.cells = np.arange(len(self.true_q), dtype=np.float64).reshape(-1, 1)
        self._first: float | None = None

    def root_pbe(self, net: nn.Module) -> float:
        """√PBE of `net` on the dataset."""
        n = len(self.actions)
        q = q_values(net, self.env, self.states)[np.arange(n), self.actions]
        q_next = q_values(net, self.env, self.next_states)[np.arange(n), self.next_actions]
        delta = self.rewards + self.gamma * self.go * q_next - q
        g = self.phi.T @ delta / n
        return math.sqrt(max(float(g @ self.c_pinv @ g), 0.0))

    def at(self, net: nn.Module, point: Point) -> dict[str, float]:
        pbe = self.root_pbe(net)
        if self._first is None:
            self._first = pbe
        return {"pbe": pbe}

    def state_dict(self) -> dict[str, Any]:
        return {"first": self._first}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._first = state["first"]

    def final(self, net: nn.Module, point: Point) -> Outputs:
        pbe = self.root_pbe(net)
        first = self._first if self._first is not None else pbe
        ve = float(np.sqrt(np.mean((q_values(net, self.env, self.cells) - self.true_q) ** 2)))
        return Outputs(
            metrics={
                "final_pbe": pbe,
                "pbe_fall": pbe / first if first > 0 else math.nan,
                "ve_over_pbe": ve / pbe if pbe > 0 else math.inf,
            }
        )
