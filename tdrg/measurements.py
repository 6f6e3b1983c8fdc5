"""What a run measures: at each evaluation point and at the end (names: docs/mlflow.md).

Reads the trained network and the env/data; returns plain metrics, tags, tables and figures
for tracking to write. Nothing here talks to MLflow.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import torch
from matplotlib.figure import Figure
from torch import nn

from tdrg.config import EvalConfig, ProbeConfig
from tdrg.data.transitions import DistinctStates
from tdrg.envs.base import PaperEnv
from tdrg.evaluate import HORIZONS, eval_starts, q_values, rollout, rollout_many
from tdrg.regimes import (
    SURVIVAL_ENVS,
    grid_truth,
    regime,
    set_means,
    state_sets,
    survival_flags,
    threshold,
)
from tdrg.robustness import perturbation_curve


@dataclass
class Final:
    """End-of-run results: summary metrics, tags, dense tables and pictures."""

    metrics: dict[str, float]
    tags: dict[str, str]
    tables: dict[str, pd.DataFrame]
    figures: dict[str, Figure]
    series: dict[str, list[tuple[int, float]]] = field(default_factory=dict)
    """Metric series not indexed by training step (robustness: step = index into eval.alphas)."""


@dataclass
class Evaluator:
    """Greedy-policy reward, state values, state sets and regimes of one run over training."""

    env: PaperEnv
    data: DistinctStates | None
    """The states whose values and sets are measured; online runs update it to the replay."""
    gamma: float
    cfg: EvalConfig
    seed: int
    """The trial seed: robustness noise depends on it only, so TD and RG of a trial share it."""
    steps: int
    device: torch.device
    probe: ProbeConfig = field(default_factory=ProbeConfig)
    """Cart Pole: which episodes the probe counts (docs/mlflow.md)."""
    terminal: str = "bootstrap"
    """The run's terminal convention (method.terminal): the ground truth of vstar_distance."""
    _rows: list[pd.DataFrame] = field(default_factory=list)
    _figures: dict[str, Figure] = field(default_factory=dict)
    _snapshot_steps: set[int] = field(default_factory=set)
    _figure_steps: set[int] = field(default_factory=set)

    def __post_init__(self) -> None:
        self.horizon = self.cfg.horizon or HORIZONS[self.env.name]
        self.starts = eval_starts(self.env, self.cfg.episodes, self.cfg.seed)
        self.threshold = threshold(self.env.step_reward, self.gamma)
        self.is_grid = self.env.name == "gridworld"
        points = list(range(0, self.steps, self.cfg.every)) + [self.steps] if self.cfg.every else []
        # online data changes between evaluations: only the last snapshot matches states.parquet
        k = self.cfg.value_snapshots if self.data is not None else min(1, self.cfg.value_snapshots)
        self._snapshot_steps = _spread(points, k)
        self._figure_steps = _spread(points, self.cfg.figures) | {self.steps}
        if self.is_grid:
            self.cell_states = self.env.as_states(np.arange(self.env.n_states))  # type: ignore[attr-defined]

    def _values(self, net: nn.Module) -> tuple[np.ndarray, np.ndarray]:
        q = q_values(net, self.env, self.data.states, self.device)
        return q.max(axis=1), q.argmax(axis=1)

    def at(self, step: int, net: nn.Module) -> dict[str, float]:
        """Metrics at one evaluation point (and the state-value table rows it adds)."""
        was_training = net.training
        net.eval()
        try:
            return self._at(step, net)
        finally:
            net.train(was_training)

    def _at(self, step: int, net: nn.Module) -> dict[str, float]:
        ro = rollout(net, self.env, self.starts, self.horizon, self.device)
        values, greedy = self._values(net)
        sets = state_sets(self.env, self.data, greedy)
        out = {
            "reward": ro.mean_return,
            "success_rate": ro.success_rate,
            "episode_length": float(np.mean(ro.lengths)),
            **set_means(values, sets),
            **{k: float(v) for k, v in sets.counts().items()},
        }
        if self.is_grid:
            qc = q_values(net, self.env, self.cell_states, self.device)
            v_cell, a_cell = qc.max(axis=1), qc.argmax(axis=1)
            out.update({f"V_s{c}": float(v) for c, v in enumerate(v_cell)})
            truth = grid_truth(self.env, self.gamma, v_cell, a_cell, self.terminal)  # type: ignore[arg-type]
            out.update(
                vstar_distance=truth["vstar_distance"],
                vstar_distance_mdp=truth["vstar_distance_mdp"],
                policy_agreement=truth["policy_agreement"],
            )
            self._rows.append(
                pd.DataFrame(
                    {"step": step, "state": np.arange(len(v_cell)), "V": v_cell, "greedy": a_cell}
                )
            )
            if step in self._figure_steps:
                from tdrg.figures.gridworld import policy_values_figure

                title = f"step {step}: reward {ro.mean_return:.2f}"
                self._figures[f"figures/policy_values_step{step:06d}.png"] = policy_values_figure(
                    self.env,
                    v_cell,
                    a_cell,
                    title,  # type: ignore[arg-type]
                )
        elif step in self._snapshot_steps:
            kind = np.where(sets.terminal, "T", np.where(sets.pre_terminal, "pT", "O"))
            self._rows.append(
                pd.DataFrame(
                    {
                        "step": step,
                        "state": np.arange(len(values)),
                        "V": values,
                        "greedy": greedy,
                        "set": kind,
                    }
                )
            )
        return out

    def final(self, net: nn.Module, last: dict[str, float], final_loss: float) -> Final:
        """Summary metrics, regime label, robustness curve, probe and tables at the end."""
        net.eval()
        values, greedy = self._values(net)
        sets = state_sets(self.env, self.data, greedy)
        label = regime(self.env.name, values, sets, self.threshold)
        metrics: dict[str, float] = {
            "final_loss": final_loss,
            "final_reward": last["reward"],
            "final_success_rate": last["success_rate"],
            "policy_success": float(last["success_rate"] >= 0.5),
            "regime_bad": float(label == "bad"),
            "threshold": self.threshold,
        }
        if self.env.name in SURVIVAL_ENVS:
            metrics.update(survival_flags(set_means(values, sets), self.threshold))
        if self.is_grid:
            # the policy outcome, apart from the value regime: the paper's 38-of-80 counts this
            ro = rollout(net, self.env, self.starts[:1], self.horizon, self.device)
            metrics["goal_reached"] = float(ro.success[0])
        tables: dict[str, pd.DataFrame] = {}
        series: dict[str, list[tuple[int, float]]] = {}
        if self._rows:
            tables["tables/state_values.parquet"] = pd.concat(self._rows, ignore_index=True)
        if not self.is_grid:
            cols = {f"s{i}": self.data.states[:, i] for i in range(self.data.states.shape[1])}
            tables["tables/states.parquet"] = pd.DataFrame(
                {"state": np.arange(len(values)), **cols}
            )
        if self.cfg.draws > 0 and self.cfg.alphas:
            starts = self.starts[: self.cfg.robustness_episodes]

            def score(m: nn.Module) -> float:
                return rollout(m, self.env, starts, self.horizon, self.device).mean_return

            def score_many(ms: list[nn.Module]) -> list[float]:
                runs = rollout_many(ms, self.env, starts, self.horizon, self.device)
                return [r.mean_return for r in runs]

            curve = perturbation_curve(
                net, list(self.cfg.alphas), self.cfg.draws, self.seed, score, score_many
            )
            tables["tables/robustness.csv"] = curve
            means = curve.groupby("alpha", sort=False)["reward"].mean()
            series["robust_reward"] = [(i, float(r)) for i, r in enumerate(means.values)]
        if self.env.name == "cartpole":
            metrics.update(self._probe(net))
        return Final(metrics, {"tdrg.regime": label}, tables, self._figures, series)

    def _probe(self, net: nn.Module) -> dict[str, float]:
        """probe_* from `probe.episodes`, and (log_both) probe_dataset_* / probe_fresh_*."""
        from tdrg.probe import dataset_probe, terminal_probe

        wanted = {self.probe.episodes} | ({"dataset", "fresh"} if self.probe.log_both else set())
        if self.cfg.probe_episodes <= 0:
            wanted.discard("fresh")
        counts: dict[str, dict[str, int]] = {}
        if "dataset" in wanted:
            counts["dataset"] = dataset_probe(
                net, self.env, self.data, device=self.device, gamma=self.gamma
            )
        if "fresh" in wanted:
            counts["fresh"] = terminal_probe(
                net, self.env, self.cfg.probe_episodes, device=self.device, gamma=self.gamma
            )
        out: dict[str, float] = {}
        if self.probe.episodes in counts:
            out.update({f"probe_{k}": float(v) for k, v in counts[self.probe.episodes].items()})
        if self.probe.log_both:
            for source, c in counts.items():
                out.update({f"probe_{source}_{k}": float(v) for k, v in c.items()})
        return out


def _spread(points: list[int], k: int) -> set[int]:
    """At most k of `points`, evenly spread and always including the last."""
    if k <= 0 or not points:
        return set()
    if k == 1:
        return {points[-1]}
    idx = np.unique(np.linspace(0, len(points) - 1, num=min(k, len(points))).round().astype(int))
    return {points[i] for i in idx}
