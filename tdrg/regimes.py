"""The paper's state sets (S_T, S_pT, S_O), their mean values, regime labels, Grid World truth.

Regime rules by the env's objective (m = `MARGIN` · |c|, c = r_s / (1 − γ)):

- Goal-reaching envs (gridworld, mountaincar, acrobot). The bad regime sets every non-terminal
  value to c (and pushes V_T to (c − r_T)/γ so that even pre-terminal states sit at c); the good
  one lifts values above c toward the goal. Label "good" when the median non-terminal value
  (S_pT ∪ S_O) or V_pT exceeds c + m, else "bad". V_pT is needed because with γ 0.93 / 0.98
  the true value of a state far from the goal is itself ≈ c; only states near the goal differ.
  Values that are flat at the threshold (all non-terminal values within m of each other and
  their median within 2m of c) are "bad" too: RG still converging onto c (e.g. all ≈ -0.177
  with c = -0.2) must not pass as good.
- Survival env (cartpole). The bad regime values pre-terminal states like survivors: label
  "bad" when V_pT > c (the paper's count: "V_pT above 1/(1−γ)"), else "good". With S_pT empty
  (the greedy policy survives every dataset state) V_T > c decides instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tdrg.data.transitions import DistinctStates
from tdrg.envs.base import PaperEnv
from tdrg.envs.gridworld import GridWorld, optimal_return, value_iteration

MARGIN = 0.1
"""Goal-reaching envs: values within MARGIN·|c| above the threshold c count as "at" it."""


def threshold(step_reward: float, gamma: float) -> float:
    """r_s / (1 − γ): the value of a state that earns the step reward forever."""
    return step_reward / (1.0 - gamma)


@dataclass(frozen=True)
class StateSets:
    """Boolean masks over the U distinct states of a dataset; they partition them."""

    terminal: np.ndarray  # S_T: next state of some terminated transition
    pre_terminal: np.ndarray  # S_pT: non-terminal, the greedy action reaches a terminal state
    other: np.ndarray  # S_O: the rest

    @property
    def nonterminal(self) -> np.ndarray:
        """S_pT ∪ S_O."""
        return ~self.terminal

    def counts(self) -> dict[str, int]:
        """Sizes of the three sets, keyed n_T, n_pT, n_O."""
        return {
            "n_T": int(self.terminal.sum()),
            "n_pT": int(self.pre_terminal.sum()),
            "n_O": int(self.other.sum()),
        }


def state_sets(env: PaperEnv, data: DistinctStates, greedy: np.ndarray) -> StateSets:
    """Split `data.states` into S_T, S_pT, S_O; `greedy` is argmax Q per distinct state (U,).

    S_pT is found by simulating the greedy action (never from the logged action).
    """
    n = len(data.states)
    greedy = np.asarray(greedy).reshape(-1)
    if len(greedy) != n:
        raise ValueError(f"greedy has {len(greedy)} actions for {n} distinct states")
    terminal = np.zeros(n, dtype=bool)
    terminal[data.next_idx[np.asarray(data.terminated, dtype=bool)]] = True
    pre_terminal = np.zeros(n, dtype=bool)
    idx = np.flatnonzero(~terminal)
    if len(idx):
        _, _, term = env.simulate(data.states[idx], greedy[idx])
        pre_terminal[idx] = np.asarray(term, dtype=bool)
    return StateSets(terminal, pre_terminal, ~terminal & ~pre_terminal)


def _mean(values: np.ndarray, mask: np.ndarray) -> float:
    return float(np.mean(values[mask])) if mask.any() else math.nan


def set_means(values: np.ndarray, sets: StateSets) -> dict[str, float]:
    """V_T, V_pT, V_O: mean of `values` (max Q per distinct state) over each set, NaN if empty."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    return {
        "V_T": _mean(v, sets.terminal),
        "V_pT": _mean(v, sets.pre_terminal),
        "V_O": _mean(v, sets.other),
    }


def regime(objective: str, values: np.ndarray, sets: StateSets, threshold: float) -> str:
    """Label the regime "good" or "bad" by the module docstring's rule for the env's objective."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    means = set_means(v, sets)
    if objective == "goal":
        level = threshold + MARGIN * abs(threshold)
        nonterminal = v[sets.nonterminal]
        median = float(np.median(nonterminal)) if len(nonterminal) else math.nan
        above = [x > level for x in (median, means["V_pT"]) if not math.isnan(x)]
        flat = len(nonterminal) > 1 and (
            float(np.ptp(nonterminal)) < MARGIN * abs(threshold)
            and abs(median - threshold) < 2 * MARGIN * abs(threshold)
        )
        return "good" if any(above) and not flat else "bad"
    if objective == "survival":
        stat = means["V_pT"] if not math.isnan(means["V_pT"]) else means["V_T"]
        return "bad" if stat > threshold else "good"
    raise ValueError(f"no regime rule for objective {objective!r} (goal | survival)")


def grid_truth(
    world: GridWorld, gamma: float, values: np.ndarray, greedy: np.ndarray
) -> dict[str, float]:
    """Compare per-cell V (n_cells,) and greedy actions (n_cells,) with value iteration's.

    vstar_distance: max |V − V*| over non-terminal cells; policy_agreement: the fraction of
    non-terminal cells whose greedy action is optimal (Q* within 1e-9 of V*); optimal_return:
    the γ-optimal policy's undiscounted return from the start.
    """
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    a = np.asarray(greedy).reshape(-1).astype(np.int64)
    if len(v) != world.n_states or len(a) != world.n_states:
        raise ValueError(f"values and greedy need one entry per cell ({world.n_states})")
    vstar, _ = value_iteration(world, gamma)
    cells = world.nonterminal_states
    qstar = world.reward_table + gamma * vstar[world.next_state_table]
    chosen = qstar[cells, a[cells]]
    optimal = chosen >= qstar[cells].max(axis=1) - 1e-9
    return {
        "vstar_distance": float(np.max(np.abs(v[cells] - vstar[cells]))),
        "policy_agreement": float(np.mean(optimal)),
        "optimal_return": optimal_return(world, gamma),
    }
