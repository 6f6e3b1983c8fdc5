"""Per group, whatever its config: TD vs RG on shared inits, regime and outcome counts.

Every group of the store gets these lines, preset or not (a hand-run sweep included); the
claims judge only the groups whose config is a paper experiment's.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from tdrg.report import groups as groups_mod
from tdrg.report import stats
from tdrg.report.verdicts import fmt, fmt_ci, method_of, pairs


def summary(g: groups_mod.Group, q: pd.DataFrame) -> list[tuple[str, str]]:
    """(what, numbers) lines for one group: runs per method, regime and outcome counts, and,
    where TD and RG share inits, the paired differences and the exact McNemar on the regime."""
    runs = g.runs
    m = method_of(runs)
    div = groups_mod.diverged(runs)
    out = [(meth.upper(), _method_line(runs, m, div, q, meth)) for meth in sorted(set(m.dropna()))]
    if {"td", "rg"} <= set(m.dropna()):
        prs, errors = pairs(runs[runs["run_id"].isin(q.index)], "td", "rg")
        out += [("pairing error", e) for e in errors]
        ta, rb = [p[1] for p in prs], [p[2] for p in prs]
        out += _paired_lines(q, ta, rb)
        out += _regime_line(q, set(runs.loc[div, "run_id"]), ta, rb)
    return out


def _method_line(
    runs: pd.DataFrame, m: pd.Series, div: pd.Series, q: pd.DataFrame, meth: str
) -> str:
    """One method's runs, diverged runs, bad regimes, goals reached and final reward."""
    sub = runs[m == meth]
    qq = q.loc[sub["run_id"]]
    nd = int(div[m == meth].sum())
    line = f"{len(sub)} runs" + (f" ({nd} diverged: they count as bad and unsolved)" if nd else "")
    bad = qq["regime_bad"].fillna(0).astype(bool) | div[m == meth].to_numpy()
    line += f"; bad regime {int(bad.sum())}/{len(sub)}"
    if qq["goal_reached"].notna().any():
        ok = qq["goal_reached"].fillna(0).astype(bool) & ~div[m == meth].to_numpy()
        line += f"; reaches the goal {int(ok.sum())}/{len(sub)}"
    fin = qq["final_reward"].to_numpy(float)
    if np.isfinite(fin).any():
        line += f"; final reward mean {fmt(float(np.nanmean(fin)))}"
    return line


def _paired_lines(q: pd.DataFrame, ta: list[str], rb: list[str]) -> list[tuple[str, str]]:
    """TD − RG on shared inits: late reward and log10 final loss, with the exact sign test."""
    out = []
    for col, what, log in (
        ("reward_late", "late-half reward TD − RG", False),
        ("final_loss", "log10 final loss TD − RG", True),
    ):
        a, b = q.loc[ta, col].to_numpy(float), q.loc[rb, col].to_numpy(float)
        if log:
            with np.errstate(divide="ignore", invalid="ignore"):
                a, b = np.log10(np.abs(a)), np.log10(np.abs(b))
        ok = np.isfinite(a) & np.isfinite(b)
        if not ok.any():
            continue
        d = stats.paired(a[ok], b[ok], "greater")
        n = d.numbers
        p = (
            f"sign test p(TD>RG)={fmt(d.p_reproduce)}, p(TD<RG)={fmt(d.p_contradict)}"
            if n["n"] >= stats.MIN_PAIRS
            else "too few pairs for a test"
        )
        out.append(
            (
                what,
                f"median {fmt(n['median'])}, mean {fmt(n['mean'])}, t 95% {fmt_ci(n['ci'])}, "
                f"n={n['n']} pairs; {p}",
            )
        )
    return out


def _regime_line(
    q: pd.DataFrame, divs: set[str], ta: list[str], rb: list[str]
) -> list[tuple[str, str]]:
    """The bad regime, RG vs TD on shared inits (a diverged run counts as bad): McNemar."""
    bad = q["regime_bad"].fillna(0).astype(bool)
    x = np.array([bool(bad.get(r, False)) or r in divs for r in rb])
    y = np.array([bool(bad.get(r, False)) or r in divs for r in ta])
    if not len(x):
        return []
    mc = stats.mcnemar(x, y)
    mn = mc.numbers
    p = fmt(mc.p_reproduce) if not math.isnan(mc.p_reproduce) else "—"
    return [
        (
            "bad regime RG vs TD",
            f"RG {mn['a_k']}/{mn['n']}, TD {mn['b_k']}/{mn['n']}; only RG {mn['a_only']}, "
            f"only TD {mn['b_only']}; exact McNemar one-sided p={p}",
        )
    ]
