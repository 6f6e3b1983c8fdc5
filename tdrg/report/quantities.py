"""Per-run quantities the claims name (`tdrg.report.claims.QUANTITIES`), from the run table and
the metric histories only."""

from __future__ import annotations

import ast
import math

import numpy as np
import pandas as pd

from tdrg.envs.gridworld import Layout, layout_from_param
from tdrg.report.claims import FINAL_METRICS, GRID_QUANTITIES
from tdrg.report.query import Store
from tdrg.tracking.names import TAG_INIT_RUN, column

FMAX = np.finfo(float).max
FINAL = FINAL_METRICS


def finite(v: np.ndarray) -> np.ndarray:
    """MLflow stores ±inf as ±float max: give them back as ±inf."""
    v = np.asarray(v, float).copy()
    v[v >= FMAX] = np.inf
    v[v <= -FMAX] = -np.inf
    return v


def layout(row: pd.Series) -> Layout | None:
    """The Grid World map of a run (param `env.layout`), or None (no map, or not a map)."""
    raw = row.get("params.env.layout")
    if not isinstance(raw, str) or not raw:
        return None
    try:
        return layout_from_param(raw)
    except ValueError:
        return None


def halves(v: np.ndarray) -> tuple[float, float]:
    """Means of the early and late half of a history (NaN-aware)."""
    v = v[np.isfinite(v)]
    if v.size < 2:
        return (math.nan, math.nan)
    h = v.size // 2
    return (float(np.mean(v[:h])), float(np.mean(v[v.size - h :])))


def value_history(store: Store, rid: str, lay: Layout) -> tuple[np.ndarray, np.ndarray]:
    """(steps, cell values (points, cells)) of a Grid World run."""
    n = lay.n_cells
    hs = [store.history(rid, f"V_s{i}") for i in range(n)]
    if not hs or any(len(h[0]) == 0 for h in hs):
        return np.zeros(0, dtype=np.int64), np.zeros((0, n))
    steps = hs[0][0]
    m = min(len(h[0]) for h in hs)
    return steps[:m], np.stack([finite(h[1][:m]) for h in hs], axis=1)


def per_run(store: Store, runs: pd.DataFrame) -> pd.DataFrame:
    """One row per run: every quantity of claims.QUANTITIES that the run defines (else NaN)."""
    final_loss = _by_run(store, "final_loss")
    goal = _by_run(store, "goal_reached")
    rows = []
    for _, r in runs.iterrows():
        rid = r["run_id"]
        q: dict[str, float] = {"run_id": rid}
        for k in FINAL:
            q[k] = float(finite([r.get(f"metrics.{k}", np.nan)])[0])
        q.update(_history_quantities(store, rid))
        q.update(_continuation_quantities(q, r, final_loss))
        q["parent_goal_reached"] = _parent(r, goal)
        q.update(_robust_quantities(store, r))
        q.update(dict.fromkeys(GRID_QUANTITIES, math.nan))
        lay = layout(r)
        if lay is not None:
            q.update(_grid_quantities(store, rid, lay))
        rows.append(q)
    return pd.DataFrame(rows)


def _by_run(store: Store, metric: str) -> dict:
    """{run_id: the run's final `metric`} over the whole store (a parent may be in no group)."""
    vals = store.runs.get(f"metrics.{metric}", pd.Series(np.nan, index=store.runs.index))
    return dict(zip(store.runs["run_id"], vals, strict=False))


def _parent(r: pd.Series, by: dict) -> float:
    """The value of the run named by tdrg.init_run in `by` (NaN without a parent)."""
    parent = r.get(column(TAG_INIT_RUN))
    return float(by.get(parent, np.nan)) if isinstance(parent, str) and parent else math.nan


def _history_quantities(store: Store, rid: str) -> dict[str, float]:
    """Reward and loss trends (late minus early half; loss in decades), the late reward, the
    late loss rise and the largest loss of the first tenth of training."""
    q: dict[str, float] = {}
    _, rew = store.history(rid, "reward")
    e, late = halves(finite(rew))
    q["reward"] = late - e
    q["reward_late"] = late
    ls, loss = store.history(rid, "loss")
    loss = finite(loss)
    with np.errstate(divide="ignore", invalid="ignore"):
        e, late = halves(np.log10(loss))
    q["loss"] = late - e  # in decades: a loss trend is judged on log10 loss
    q["loss_rises_late"] = rises_late(ls, loss)
    q["loss_max_early"] = math.nan
    if loss.size:
        cut = ls[0] + 0.1 * (ls[-1] - ls[0])
        q["loss_max_early"] = float(np.nanmax(loss[ls <= cut]))
    return q


def _continuation_quantities(q: dict, r: pd.Series, final_loss: dict) -> dict[str, float]:
    """A continued run: its parent's final loss and the early loss spike over the higher of
    the parent's and its own final level."""
    parent = r.get(column(TAG_INIT_RUN))
    parent_loss = (
        float(final_loss.get(parent, np.nan)) if isinstance(parent, str) and parent else math.nan
    )
    levels = [v for v in (parent_loss, q["final_loss"]) if math.isfinite(v)]
    level = max(levels) if levels else math.nan
    spike = q["loss_max_early"] / level if math.isfinite(level) and level > 0 else math.nan
    return {"parent_final_loss": parent_loss, "loss_spike_ratio": spike}


def _robust_quantities(store: Store, r: pd.Series) -> dict[str, float]:
    """The robustness curve's mean over alphas, its decrement R(0) - R(alpha > 0) (kept for
    the figures; no claim reads it) and its reward at each alpha > 0."""
    al = alphas(r)
    curve = robust(store, r["run_id"], al) if al else np.zeros(0)
    dec = math.nan
    if curve.size > 1 and al[0] == 0:
        dec = float(np.mean(curve[0] - curve[1:]))
    small = [j for j, a in enumerate(al) if 0 < a <= SMALL_ALPHA]
    drop = math.nan
    if small and al and al[0] == 0 and curve.size:
        drop = float(curve[0] - np.mean(curve[small]))
    out = {
        "robust_mean": float(np.mean(curve)) if curve.size else math.nan,
        "robust_decrement": dec,
        "robust_small_drop": drop,
    }
    out.update({f"{NOISY}{j}": float(curve[j]) for j, a in enumerate(al) if a > 0})
    return out


SMALL_ALPHA = 1e-3
"""A "small" perturbation: alpha at most 1e-3, below a tenth of the initial weights' standard
deviation at the paper's width (uniform ±1/sqrt(1024): sd 0.018); `robust_small_drop` is
R(0) minus the mean reward under noise at those alphas."""

NOISY = "robust_at_"
"""Prefix of the per-alpha rewards under noise, `robust_at_<index into eval.alphas>`, alpha > 0
only (the per_alpha claims compare TD and RG at each noise scale)."""


def noisy_columns(q: pd.DataFrame) -> list[str]:
    """The per-alpha reward columns of a quantities frame, in alpha order."""
    cols = [c for c in q.columns if isinstance(c, str) and c.startswith(NOISY)]
    return sorted(cols, key=lambda c: int(c[len(NOISY) :]))


def _grid_quantities(store: Store, rid: str, lay: Layout) -> dict[str, float]:
    """The Grid World quantities from the final cell values (and their history)."""
    steps, vals = value_history(store, rid, lay)
    if not len(vals):
        return {}
    nonterminal, traps, goals = list(lay.nonterminal), list(lay.traps), list(lay.goals)
    v = vals[-1]
    q = {
        "V_nonterminal_mean": float(np.mean(v[nonterminal])),
        "V_nonterminal_min": float(np.min(v[nonterminal])),
        "V_nonterminal_max": float(np.max(v[nonterminal])),
    }
    if len(vals) >= 2:
        h = len(vals) // 2
        early, late_v = vals[:h].mean(axis=0), vals[len(vals) - h :].mean(axis=0)
        q["V_all_fall"] = float(np.all(late_v < early))
    q["V_goal"] = float(np.mean(v[goals]))
    order = np.argsort(-v)
    q["traps_highest"] = float(set(order[: len(traps)]) == set(traps))
    q["goal_lowest"] = float(np.argmin(v) in goals)
    e, late = halves(vals[:, nonterminal].mean(axis=1))
    q["V_nonterminal_mean_trend"] = late - e
    e, late = halves(vals[:, goals].mean(axis=1))
    q["V_goal_trend"] = late - e
    q["V_all_rise_early"] = rise_early(steps, vals)
    q["V_monotone_share"] = monotone_share(v, lay)
    q["V_spike_early"] = spike_early(steps, vals[:, nonterminal].mean(axis=1))
    return q


def spike_early(steps: np.ndarray, mean_v: np.ndarray) -> float:
    """How far the mean cell value's peak in the first tenth of training stands above both its
    first and its last value (an impulse, the paper's Fig. 7 d: "the loss and state value
    increase dramatically" at the beginning); NaN with fewer than three points."""
    ok = np.isfinite(mean_v)
    if ok.sum() < 3:
        return math.nan
    st, m = steps[ok], mean_v[ok]
    early = st <= st[0] + 0.1 * (st[-1] - st[0])
    return float(np.max(m[early]) - max(m[0], m[-1]))


def monotone_share(v: np.ndarray, lay: Layout) -> float:
    """The share of non-terminal cells with a path of rising values to a pre-terminal cell of
    a goal (a non-terminal neighbour of one): the paper's monotonicity (td-vs-rg.tex l. 220),
    "there exists a path from the state to the pre-terminal state of the goal, where the state
    value monotonically increases". Moves are the four grid steps; traps and goals end a path."""
    ends, nonterminal = set(lay.terminals), list(lay.nonterminal)

    def neighbours(c: int) -> list[int]:
        r, k = lay.coords(c)
        out = []
        for dr, dk in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            if 0 <= r + dr < lay.height and 0 <= k + dk < lay.width:
                out.append(lay.index(r + dr, k + dk))
        return out

    reach = {c: any(n in lay.goals for n in neighbours(c)) for c in nonterminal}
    for c in sorted(nonterminal, key=lambda c: -v[c]):  # higher cells are settled first
        if not reach[c]:
            reach[c] = any(n not in ends and v[n] > v[c] and reach[n] for n in neighbours(c))
    return float(np.mean([reach[c] for c in nonterminal])) if nonterminal else math.nan


def rise_early(steps: np.ndarray, vals: np.ndarray) -> float:
    """1 if every cell's value at the first point past a tenth of training is above its first
    value (the paper's "all state value functions increase with the training step initially"),
    0 if not, NaN with fewer than two points before the end."""
    if len(steps) < 3:
        return math.nan
    cut = steps[0] + 0.1 * (steps[-1] - steps[0])
    j = int(np.searchsorted(steps, cut))
    j = min(max(j, 1), len(steps) - 1)
    return float(np.all(vals[j] > vals[0]))


def rises_late(steps: np.ndarray, loss: np.ndarray) -> float:
    """1 if the loss ends above twice its minimum and the minimum comes before 80 % of the
    run (the paper's "the loss is increasing in the later stage"), else 0; NaN without a loss."""
    ok = np.isfinite(loss)
    if ok.sum() < 2:
        return math.nan
    st, v = steps[ok], loss[ok]
    i = int(np.argmin(v))
    before = st[i] < st[0] + 0.8 * (st[-1] - st[0])
    return float(bool(v[-1] > 2 * v[i] and before))


def robust(store: Store, rid: str, alphas: list[float]) -> np.ndarray:
    """robust_reward by alpha (step = index into eval.alphas)."""
    st, v = store.history(rid, "robust_reward")
    out = np.full(len(alphas), np.nan)
    for s, x in zip(st, finite(v), strict=True):
        if 0 <= s < len(alphas):
            out[s] = x
    return out


def alphas(row: pd.Series) -> list[float]:
    raw = row.get("params.eval.alphas")
    try:
        return [float(a) for a in ast.literal_eval(raw)]
    except (ValueError, SyntaxError, TypeError):
        return []
