"""Per-run quantities the claims name (`tdrg.report.claims.QUANTITIES`), from the run table and
the metric histories only."""

from __future__ import annotations

import ast
import math

import numpy as np
import pandas as pd

from tdrg.report.claims import FINAL_METRICS
from tdrg.report.query import Store

FMAX = np.finfo(float).max
FINAL = FINAL_METRICS


def finite(v: np.ndarray) -> np.ndarray:
    """MLflow stores ±inf as ±float max: give them back as ±inf."""
    v = np.asarray(v, float).copy()
    v[v >= FMAX] = np.inf
    v[v <= -FMAX] = -np.inf
    return v


def layout(row: pd.Series) -> tuple[str, ...] | None:
    """The Grid World map of a run (param `env.layout`), or None."""
    raw = row.get("params.env.layout")
    if not isinstance(raw, str) or not raw:
        return None
    try:
        rows = ast.literal_eval(raw)
    except (ValueError, SyntaxError):
        rows = raw.strip("[]").replace("'", "").replace('"', "").split(",")
    return tuple(str(r).strip() for r in rows)


def cells(lay: tuple[str, ...]) -> dict[str, list[int]]:
    flat = "".join(lay)
    kinds = {"T": "traps", "G": "goals"}
    out = {"traps": [], "goals": [], "nonterminal": []}
    for i, ch in enumerate(flat):
        out[kinds.get(ch, "nonterminal")].append(i)
    return out


def halves(v: np.ndarray) -> tuple[float, float]:
    """Means of the early and late half of a history (NaN-aware)."""
    v = v[np.isfinite(v)]
    if v.size < 2:
        return (math.nan, math.nan)
    h = v.size // 2
    return (float(np.mean(v[:h])), float(np.mean(v[v.size - h :])))


def value_history(store: Store, rid: str, lay) -> tuple[np.ndarray, np.ndarray]:
    """(steps, cell values (points, cells)) of a Grid World run."""
    n = len("".join(lay))
    hs = [store.history(rid, f"V_s{i}") for i in range(n)]
    if not hs or any(len(h[0]) == 0 for h in hs):
        return np.zeros(0, dtype=np.int64), np.zeros((0, n))
    steps = hs[0][0]
    m = min(len(h[0]) for h in hs)
    return steps[:m], np.stack([finite(h[1][:m]) for h in hs], axis=1)


def per_run(store: Store, runs: pd.DataFrame) -> pd.DataFrame:
    """One row per run: every quantity of claims.QUANTITIES that the run defines (else NaN)."""
    rows = []
    final_loss = dict(
        zip(store.runs["run_id"], store.runs.get("metrics.final_loss", np.nan), strict=False)
    )
    for _, r in runs.iterrows():
        rid = r["run_id"]
        q: dict[str, float] = {"run_id": rid}
        for k in FINAL:
            q[k] = float(finite([r.get(f"metrics.{k}", np.nan)])[0])
        _, rew = store.history(rid, "reward")
        rew = finite(rew)
        e, late = halves(rew)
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
        parent = r.get("tags.tdrg.init_run")
        q["parent_final_loss"] = (
            float(final_loss.get(parent, np.nan))
            if isinstance(parent, str) and parent
            else math.nan
        )
        levels = [v for v in (q["parent_final_loss"], q["final_loss"]) if math.isfinite(v)]
        level = max(levels) if levels else math.nan
        q["loss_spike_ratio"] = (
            q["loss_max_early"] / level if math.isfinite(level) and level > 0 else math.nan
        )
        al = alphas(r)
        curve = robust(store, rid, al) if al else np.zeros(0)
        q["robust_mean"] = float(np.mean(curve)) if curve.size else math.nan
        q["robust_decrement"] = math.nan
        if curve.size > 1 and al[0] == 0:
            q["robust_decrement"] = float(np.mean(curve[0] - curve[1:]))
        for k in (
            "V_nonterminal_mean",
            "V_nonterminal_min",
            "V_goal",
            "V_all_fall",
            "traps_highest",
            "goal_lowest",
        ):
            q[k] = math.nan
        lay = layout(r)
        if lay is not None:
            c = cells(lay)
            _, vals = value_history(store, rid, lay)
            if len(vals):
                v = vals[-1]
                q["V_nonterminal_mean"] = float(np.mean(v[c["nonterminal"]]))
                q["V_nonterminal_min"] = float(np.min(v[c["nonterminal"]]))
                if len(vals) >= 2:
                    h = len(vals) // 2
                    early, late_v = vals[:h].mean(axis=0), vals[len(vals) - h :].mean(axis=0)
                    q["V_all_fall"] = float(np.all(late_v < early))
                q["V_goal"] = float(np.mean(v[c["goals"]]))
                order = np.argsort(-v)
                nt = len(c["traps"])
                q["traps_highest"] = float(set(order[:nt]) == set(c["traps"]))
                q["goal_lowest"] = float(np.argmin(v) in c["goals"])
                e, late = halves(vals[:, c["nonterminal"]].mean(axis=1))
                q["V_nonterminal_mean_trend"] = late - e
        rows.append(q)
    return pd.DataFrame(rows)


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
