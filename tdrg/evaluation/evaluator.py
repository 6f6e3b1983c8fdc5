"""What a run measures over training and at its end (names: docs/mlflow.md).

Reads the network and the env/data; returns plain metrics, tags, tables and figures for
tracking to write. What differs between envs comes from the env (horizon, starts, success,
objective) and the measurements it is registered with, so nothing here branches on an env's
name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import torch
from matplotlib.figure import Figure
from torch import nn

from tdrg.config import Config
from tdrg.data.transitions import DistinctStates
from tdrg.envs.base import PaperEnv
from tdrg.evaluation.measurements import Measurement, Point
from tdrg.evaluation.regimes import regime, set_means, state_sets, survival_flags, threshold
from tdrg.evaluation.robustness import perturbation_curve
from tdrg.evaluation.rollout import q_values, rollout, rollout_many


@dataclass
class Final:
    """End-of-run results: summary metrics, the regime label, dense tables and pictures."""

    metrics: dict[str, float]
    regime: str
    """`good` or `bad` (tdrg/evaluation/regimes.py); tracking writes it as the `tdrg.regime` tag."""
    tables: dict[str, pd.DataFrame]
    figures: dict[str, Figure | bytes]
    series: dict[str, list[tuple[int, float]]] = field(default_factory=dict)
    """Metric series not indexed by training step (robustness: step = index into eval.alphas)."""


@dataclass
class Evaluator:
    """Greedy-policy reward, state values, state sets and regimes of one run over training."""

    env: PaperEnv
    run: Config
    """The run's config: γ, `eval`, the trial seed (robustness noise depends on it only, so TD
    and RG of a trial share it), the steps, and what the env's extras need."""
    device: torch.device
    fixed_data: bool = True
    """False when the measured states change between evaluations (online: the replay)."""
    extras: list[Measurement] = field(default_factory=list)
    """The env's own measurements (tdrg/run/registry.py wires them), called at every point."""
    last: dict[str, float] = field(default_factory=dict)
    """The metrics of the latest evaluation point."""

    def __post_init__(self) -> None:
        self.cfg, self.gamma, self.seed = self.run.eval, self.run.gamma, self.run.seed
        self.steps = self.run.train.steps
        self.horizon = self.cfg.horizon or self.env.horizon
        self.starts = self.env.eval_starts(self.cfg.episodes, self.cfg.seed)
        self.threshold = threshold(self.env.step_reward, self.gamma)
        every = self.cfg.every
        points = list(range(0, self.steps, every)) + [self.steps] if every else []
        # changing data: only the last snapshot matches the final states table
        k = self.cfg.value_snapshots if self.fixed_data else min(1, self.cfg.value_snapshots)
        self._snapshot_steps = _spread(points, k)
        self._figure_steps = _spread(points, self.cfg.figures) | {self.steps}

    def _point(self, step: int, net: nn.Module, data: DistinctStates, reward: float) -> Point:
        q = q_values(net, self.env, data.states, self.device)
        values, greedy = q.max(axis=1), q.argmax(axis=1)
        sets = state_sets(self.env, data, greedy)
        return Point(
            step,
            data,
            values,
            greedy,
            sets,
            reward,
            snapshot=step in self._snapshot_steps,
            picture=step in self._figure_steps,
        )

    def at(self, step: int, net: nn.Module, data: DistinctStates) -> dict[str, float]:
        """Metrics at one evaluation point, over the distinct states `data`."""
        was_training = net.training
        net.eval()
        try:
            ro = rollout(net, self.env, self.starts, self.horizon, self.device)
            point = self._point(step, net, data, ro.mean_return)
            out = {
                "reward": ro.mean_return,
                "success_rate": ro.success_rate,
                "episode_length": float(np.mean(ro.lengths)),
                **set_means(point.values, point.sets),
                **{k: float(v) for k, v in point.sets.counts().items()},
            }
            for extra in self.extras:
                out.update(extra.at(net, point))
        finally:
            net.train(was_training)
        self.last = out
        return out

    def state_dict(self) -> dict[str, Any]:
        """What evaluation accumulated so far (the latest point, the extras' tables)."""
        return {"last": dict(self.last), "extras": [m.state_dict() for m in self.extras]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.last = dict(state["last"])
        for m, st in zip(self.extras, state["extras"], strict=True):
            m.load_state_dict(st)

    def final(self, net: nn.Module, data: DistinctStates, final_loss: float) -> Final:
        """Summary metrics, regime label, robustness curve, extras' outputs at the end."""
        net.eval()
        point = self._point(self.steps, net, data, self.last["reward"])
        regimes = getattr(self.env, "regimes", True)
        label = regime(self.env.objective, point.values, point.sets, self.threshold)
        label = label if regimes else "n/a"
        metrics = {
            "final_loss": final_loss,
            "final_reward": self.last["reward"],
            "final_success_rate": self.last["success_rate"],
            "policy_success": float(self.last["success_rate"] >= 0.5),
        }
        if regimes:
            metrics.update({"regime_bad": float(label == "bad"), "threshold": self.threshold})
        if regimes and self.env.objective == "survival":
            metrics.update(survival_flags(set_means(point.values, point.sets), self.threshold))
        tables: dict[str, pd.DataFrame] = {}
        figures: dict[str, Figure | bytes] = {}
        series: dict[str, list[tuple[int, float]]] = {}
        for extra in self.extras:
            out = extra.final(net, point)
            metrics.update(out.metrics)
            tables.update(out.tables)
            figures.update(out.figures)
        if self.cfg.draws > 0 and self.cfg.alphas:
            curve = self._robustness(net)
            tables["tables/robustness.csv"] = curve
            means = curve.groupby("alpha", sort=False)["reward"].mean()
            series["robust_reward"] = [(i, float(r)) for i, r in enumerate(means.values)]
        return Final(metrics, label, tables, figures, series)

    def _robustness(self, net: nn.Module) -> pd.DataFrame:
        starts = self.starts[: self.cfg.robustness_episodes]

        def score(m: nn.Module) -> float:
            return rollout(m, self.env, starts, self.horizon, self.device).mean_return

        def score_many(ms: list[nn.Module]) -> list[float]:
            return [
                r.mean_return for r in rollout_many(ms, self.env, starts, self.horizon, self.device)
            ]

        return perturbation_curve(
            net, list(self.cfg.alphas), self.cfg.draws, self.seed, score, score_many
        )


def _spread(points: list[int], k: int) -> set[int]:
    """At most k of `points`, evenly spread and always including the last."""
    if k <= 0 or not points:
        return set()
    if k == 1:
        return {points[-1]}
    idx = np.unique(np.linspace(0, len(points) - 1, num=min(k, len(points))).round().astype(int))
    return {points[i] for i in idx}
