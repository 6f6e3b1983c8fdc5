"""Per-env extra measurements, called by the evaluator through one protocol.

Each env's are wired at registration (tdrg/run/registry.py): Grid World adds per-cell values,
the distance to V* and policy pictures; classic control stores value snapshots over the
dataset's states;
Cart Pole adds the paper's terminal-value probe. Names: docs/mlflow.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import torch
from matplotlib.figure import Figure
from torch import nn

from tdrg.data.transitions import DistinctStates
from tdrg.evaluation.regimes import StateSets
from tdrg.evaluation.rollout import q_values, rollout


def frame_state(df: pd.DataFrame) -> dict[str, Any]:
    """A DataFrame as tensors (numeric columns, dtype kept) and string lists."""
    out: dict[str, Any] = {}
    for c in df.columns:
        col = df[c].to_numpy()
        out[str(c)] = torch.from_numpy(col.copy()) if col.dtype.kind in "biuf" else list(col)
    return out


def frame_load(state: dict[str, Any]) -> pd.DataFrame:
    """The DataFrame `frame_state` made tensors of (a checkpoint holds tensors and lists)."""
    return pd.DataFrame(
        {k: v.numpy() if isinstance(v, torch.Tensor) else np.asarray(v) for k, v in state.items()}
    )


@dataclass(frozen=True)
class Point:
    """What the evaluator measured at one evaluation point (or at the end)."""

    step: int
    data: DistinctStates
    """The distinct states that values and sets are over (the dataset's, or the replay's)."""
    values: np.ndarray
    greedy: np.ndarray
    sets: StateSets
    reward: float
    snapshot: bool = False
    """Store values over all states at this point (a spread of `eval.value_snapshots`)."""
    picture: bool = False
    """Draw this point (a spread of `eval.figures`, and the last)."""


@dataclass
class Outputs:
    """End-of-run results of one measurement."""

    metrics: dict[str, float] = field(default_factory=dict)
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Figure | bytes] = field(default_factory=dict)
    """Pictures by artifact path: a figure, or its PNG already rendered."""


class Measurement:
    """An env's own measurement: metrics at each evaluation point, outputs at the end.

    What it accumulates between points is in `state_dict` (tensors, plain data), so a resumed
    run ends with the same outputs as an uninterrupted one.
    """

    def at(self, net: nn.Module, point: Point) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        pass

    def final(self, net: nn.Module, point: Point) -> Outputs:
        return Outputs()


class ValueSnapshots(Measurement):
    """V and the greedy action over every distinct state at snapshot points, and the states."""

    def __init__(self) -> None:
        self._rows: list[pd.DataFrame] = []

    def at(self, net: nn.Module, point: Point) -> dict[str, float]:
        if point.snapshot:
            sets = point.sets
            kind = np.where(sets.terminal, "T", np.where(sets.pre_terminal, "pT", "O"))
            self._rows.append(
                pd.DataFrame(
                    {
                        "step": point.step,
                        "state": np.arange(len(point.values)),
                        "V": point.values,
                        "greedy": point.greedy,
                        "set": kind,
                    }
                )
            )
        return {}

    def state_dict(self) -> dict[str, Any]:
        return {"rows": [frame_state(r) for r in self._rows]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._rows = [frame_load(r) for r in state["rows"]]

    def final(self, net: nn.Module, point: Point) -> Outputs:
        states = point.data.states
        cols = {f"s{i}": states[:, i] for i in range(states.shape[1])}
        tables = {"tables/states.parquet": pd.DataFrame({"state": np.arange(len(states)), **cols})}
        if self._rows:
            tables["tables/state_values.parquet"] = pd.concat(self._rows, ignore_index=True)
        return Outputs(tables=tables)


class GridCells(Measurement):
    """Grid World: V of every cell, distance to V* and policy agreement, policy pictures, and
    whether the final greedy policy reaches the goal (the paper's 38-of-80 counts that)."""

    def __init__(self, world: Any, gamma: float, terminal: str, horizon: int) -> None:
        self.world, self.gamma, self.terminal, self.horizon = world, gamma, terminal, horizon
        self.cell_states = world.as_states(np.arange(world.n_states))
        self._rows: list[pd.DataFrame] = []
        self._figures: dict[str, bytes] = {}

    def at(self, net: nn.Module, point: Point) -> dict[str, float]:
        from tdrg.evaluation.regimes import grid_truth

        qc = q_values(net, self.world, self.cell_states)
        v_cell, a_cell = qc.max(axis=1), qc.argmax(axis=1)
        out = {f"V_s{c}": float(v) for c, v in enumerate(v_cell)}
        truth = grid_truth(self.world, self.gamma, v_cell, a_cell, self.terminal)
        out.update(
            vstar_distance=truth["vstar_distance"],
            vstar_distance_mdp=truth["vstar_distance_mdp"],
            policy_agreement=truth["policy_agreement"],
        )
        self._rows.append(
            pd.DataFrame(
                {"step": point.step, "state": np.arange(len(v_cell)), "V": v_cell, "greedy": a_cell}
            )
        )
        if point.picture:
            from tdrg.evaluation.figures import png_bytes, policy_values_figure

            title = f"step {point.step}: reward {point.reward:.2f}"
            name = f"figures/policy_values_step{point.step:06d}.png"
            fig = policy_values_figure(self.world, v_cell, a_cell, title)
            self._figures[name] = png_bytes(fig)
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"rows": [frame_state(r) for r in self._rows], "figures": dict(self._figures)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._rows = [frame_load(r) for r in state["rows"]]
        self._figures = dict(state["figures"])

    def final(self, net: nn.Module, point: Point) -> Outputs:
        tables = {}
        if self._rows:
            tables["tables/state_values.parquet"] = pd.concat(self._rows, ignore_index=True)
        start = self.world.eval_starts(1, 0)
        reached = rollout(net, self.world, start, self.horizon).success[0]
        metrics = {"goal_reached": float(reached)}  # the policy outcome, apart from the regime
        return Outputs(metrics=metrics, tables=tables, figures=dict(self._figures))


class TerminalProbe(Measurement):
    """Cart Pole: the paper's count of episode ends whose value is above r_s / (1 − γ), over
    the run's own episodes (dataset; online: the replay's) and/or fresh random play."""

    def __init__(self, env: Any, gamma: float, probe: Any, fresh_episodes: int) -> None:
        self.env, self.gamma, self.probe, self.fresh_episodes = env, gamma, probe, fresh_episodes

    def final(self, net: nn.Module, point: Point) -> Outputs:
        from tdrg.evaluation.probe import dataset_probe, terminal_probe

        wanted = {self.probe.episodes} | ({"dataset", "fresh"} if self.probe.log_both else set())
        if self.fresh_episodes <= 0:
            wanted.discard("fresh")
        counts: dict[str, dict[str, int]] = {}
        if "dataset" in wanted:
            counts["dataset"] = dataset_probe(net, self.env, point.data, gamma=self.gamma)
        if "fresh" in wanted:
            counts["fresh"] = terminal_probe(net, self.env, self.fresh_episodes, gamma=self.gamma)
        out: dict[str, float] = {}
        if self.probe.episodes in counts:
            out.update({f"probe_{k}": float(v) for k, v in counts[self.probe.episodes].items()})
        if self.probe.log_both:
            for source, c in counts.items():
                out.update({f"probe_{source}_{k}": float(v) for k, v in c.items()})
        return Outputs(metrics=out)
