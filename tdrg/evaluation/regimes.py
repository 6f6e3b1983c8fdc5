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
- Survival env (cartpole), the paper's rule (the paragraph after its 7.6923 derivation):
  "good" when V_O < c, V_pT ≪ c and V_T small, else "bad". "≪ c" and "small" are read as
  below c − `SURVIVAL_FAR`·|c| (= 0 for any γ, as c = 1/(1 − γ) > 0): a pre-terminal or
  terminal state worth less than nothing, i.e. at least |c| below the survival value (γ 0.87:
  7.69 → 0; γ 0.8: 5 → 0). The paper's good runs sit far below it (TD V_pT ≈ −30, V_T < −30)
  and its bad ones above c. Each part is its own flag (`survival_flags`); a part over an empty
  set is vacuous (flag NaN, not counted against the label). docs/regimes.md has the details.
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

SURVIVAL_FAR = 1.0
"""Cart Pole: V_pT and V_T count as "far below" / "small" under c − SURVIVAL_FAR·|c|."""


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
        flags = survival_flags(means, threshold)
        return "good" if all(f == 1.0 for f in flags.values() if not math.isnan(f)) else "bad"
    raise ValueError(f"no regime rule for objective {objective!r} (goal | survival)")


def survival_flags(means: dict[str, float], threshold: float) -> dict[str, float]:
    """The three parts of the paper's Cart Pole rule as 1.0 / 0.0 (NaN: the set is empty).

    regime_VO_below: V_O < c; regime_VpT_below: V_pT < c − SURVIVAL_FAR·|c| ("V_pT ≪ c");
    regime_VT_below: V_T < c − SURVIVAL_FAR·|c| ("a small V_T"). `means` as `set_means` gives.
    """
    far = threshold - SURVIVAL_FAR * abs(threshold)

    def flag(x: float, level: float) -> float:
        return math.nan if math.isnan(x) else float(x < level)

    return {
        "regime_VO_below": flag(means["V_O"], threshold),
        "regime_VpT_below": flag(means["V_pT"], far),
        "regime_VT_below": flag(means["V_T"], far),
    }


def bootstrapped_values(
    world: GridWorld, gamma: float, terminal_values: np.ndarray, tol: float = 1e-12
) -> np.ndarray:
    """Value iteration with terminal cells held at `terminal_values` (n_cells,; others unused).

    The ground truth of bootstrapping through terminals: there the Bellman equations of the
    dataset leave V(terminal) free, so this is the unique zero-residual V given the run's own
    terminal values. With terminal values 0 it is V* of the real MDP.
    """
    term = world.terminal_mask
    fixed = np.where(term, np.asarray(terminal_values, dtype=np.float64).reshape(-1), 0.0)
    v = fixed.copy()
    for _ in range(100_000):
        v_new = np.where(term, fixed, world.backup(v, gamma).max(axis=1))
        if np.max(np.abs(v_new - v)) < tol:
            return v_new
        v = v_new
    raise RuntimeError("value iteration did not converge")


def grid_truth(
    world: GridWorld,
    gamma: float,
    values: np.ndarray,
    greedy: np.ndarray,
    terminal: str = "bootstrap",
) -> dict[str, float]:
    """Compare per-cell V (n_cells,) and greedy actions (n_cells,) with value iteration's.

    vstar_distance: max |V − V^c| over non-terminal cells, V^c the ground truth under the run's
    terminal convention (`terminal`): bootstrap, value iteration with the terminal cells held at
    the run's own V there (`bootstrapped_values`); mask, V* (terminal values 0).
    vstar_distance_mdp: max |V − V*| over non-terminal cells, V* of the real MDP, either way.
    policy_agreement: the fraction of non-terminal cells whose greedy action is optimal in the
    real MDP (Q* within 1e-9 of V*); optimal_return: the γ-optimal policy's undiscounted return
    from the start.
    """
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    a = np.asarray(greedy).reshape(-1).astype(np.int64)
    if len(v) != world.n_states or len(a) != world.n_states:
        raise ValueError(f"values and greedy need one entry per cell ({world.n_states})")
    vstar, _ = value_iteration(world, gamma)
    cells = world.nonterminal_states
    qstar = world.backup(vstar, gamma)
    chosen = qstar[cells, a[cells]]
    optimal = chosen >= qstar[cells].max(axis=1) - 1e-9
    if terminal == "bootstrap":
        truth = bootstrapped_values(world, gamma, v)
    elif terminal == "mask":
        truth = vstar
    else:
        raise ValueError(f"unknown terminal convention {terminal!r}; choose bootstrap or mask")
    return {
        "vstar_distance": float(np.max(np.abs(v[cells] - truth[cells]))),
        "vstar_distance_mdp": float(np.max(np.abs(v[cells] - vstar[cells]))),
        "policy_agreement": float(np.mean(optimal)),
        "optimal_return": optimal_return(world, gamma),
    }
