"""Weight norms and the error against known true values: whether a run's parameters grow without
bound (Baird's star) while its values should stay at the truth."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from torch import nn

from tdrg.evaluation.measurements import Measurement, Outputs, Point
from tdrg.evaluation.rollout import q_values


def weight_norm(net: nn.Module) -> float:
    """The Euclidean norm of all parameters together, in float64."""
    with torch.no_grad():
        total = sum(float(p.detach().double().square().sum()) for p in net.parameters())
    return math.sqrt(total)


class WeightGrowth(Measurement):
    """`weight_norm` and `value_error` (RMS of Q − Q_true over every state and action) at every
    point; at the end `weight_growth` = final norm / norm at the first point (step 0) and
    `value_error_fall` = final value error / the first point's."""

    def __init__(self, env: Any, true_q: np.ndarray) -> None:
        self.env, self.true_q = env, np.asarray(true_q, dtype=np.float64)
        self.states = np.arange(len(self.true_q), dtype=np.float64).reshape(-1, 1)
        self._first: float | None = None
        self._first_error: float | None = None

    def _metrics(self, net: nn.Module) -> dict[str, float]:
        q = q_values(net, self.env, self.states)
        err = float(np.sqrt(np.mean((q - self.true_q) ** 2)))
        return {"weight_norm": weight_norm(net), "value_error": err}

    def at(self, net: nn.Module, point: Point) -> dict[str, float]:
        out = self._metrics(net)
        if self._first is None:
            self._first = out["weight_norm"]
            self._first_error = out["value_error"]
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"first": self._first, "first_error": self._first_error}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._first = state["first"]
        self._first_error = state.get("first_error")

    def final(self, net: nn.Module, point: Point) -> Outputs:
        out = self._metrics(net)
        first = self._first if self._first else out["weight_norm"]
        growth = out["weight_norm"] / first if first > 0 else math.nan
        err0 = self._first_error if self._first_error is not None else out["value_error"]
        fall = out["value_error"] / err0 if err0 > 0 else math.nan
        return Outputs(
            metrics={
                "final_weight_norm": out["weight_norm"],
                "weight_growth": growth,
                "value_error_fall": fall,
            }
        )
