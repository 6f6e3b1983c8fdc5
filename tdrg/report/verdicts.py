"""A verdict per claim of conf/claims.yaml, per (scale, commit) group of runs (docs/report.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from tdrg import claims as claims_mod
from tdrg.report import quantities, stats
from tdrg.report.query import Store

REPRODUCED, CONTRADICTED, INCONCLUSIVE, NOT_RUN = (
    "reproduced",
    "contradicted",
    "inconclusive",
    "not run",
)
COUNT_MAX_WIDTH = 0.5
"""A count whose Clopper-Pearson interval is wider than this decides nothing (too few runs)."""
ALPHA = 0.05
"""A count is contradicted when Fisher's exact test against the paper's count gives p < ALPHA."""


def command(experiment: str) -> str:
    return f"python -m tdrg.train -m +experiment={experiment} scale=quick"


@dataclass
class Verdict:
    claim: claims_mod.Claim
    group: str
    verdict: str
    ours: str
    paper: str
    detail: str = ""
    numbers: dict = field(default_factory=dict)


def finished(store: Store) -> pd.DataFrame:
    """The FINISHED runs that count: of runs repeating one run key, only the latest."""
    r = store.runs
    if r.empty:
        return r
    fin = r[r["status"] == "FINISHED"]
    return fin.drop(superseded(fin).index)


def superseded(fin: pd.DataFrame) -> pd.DataFrame:
    """FINISHED runs that a later FINISHED run with the same `tdrg.run_key` repeats (the same
    config, seed, stack place and code, e.g. rerun with `resume=false`): counted once, not twice."""
    col = "tags.tdrg.run_key"
    if col not in fin or fin.empty:
        return fin.iloc[0:0]
    keyed = fin[fin[col].fillna("").astype(str) != ""].sort_values("start_time", kind="stable")
    return keyed[keyed.duplicated(col, keep="last")]


def groups_key(runs: pd.DataFrame) -> pd.Series:
    """'<scale> scale · commit <sha>' of each run."""
    return (
        runs["tags.tdrg.scale"].fillna("?")
        + " scale · commit "
        + runs["tags.tdrg.git_commit"].fillna("?").str.slice(0, 12)
    )


def groups(runs: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """Runs split by (scale, commit): no statistic mixes them."""
    if runs.empty:
        return []
    return [(k, g) for k, g in runs.groupby(groups_key(runs), sort=True)]


def select(runs: pd.DataFrame, c: claims_mod.Claim) -> pd.DataFrame:
    r = runs[runs["tags.tdrg.experiment"] == c.experiment]
    if "tags.tdrg.init_run" in r:
        second = r["tags.tdrg.init_run"].fillna("").astype(str) != ""
    else:
        second = pd.Series(False, index=r.index)
    stage = c.select.get("stage")
    if stage == "second":
        r = r[second]
    elif stage == "first":
        r = r[~second]
    return r


def method_of(runs: pd.DataFrame) -> pd.Series:
    return runs["tags.tdrg.method"].fillna(runs.get("params.method.name"))


def _fmt(x: float) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "nan"
    a = abs(x)
    return f"{x:.3g}" if a == 0 or 1e-3 <= a < 1e5 else f"{x:.2e}"


def _ci(ci) -> str:
    return f"[{_fmt(ci[0])}, {_fmt(ci[1])}]"


def _sign(lo: float, hi: float, direction: str) -> str:
    if math.isnan(lo) or math.isnan(hi):
        return INCONCLUSIVE
    if direction == "greater":
        return REPRODUCED if lo > 0 else CONTRADICTED if hi < 0 else INCONCLUSIVE
    if direction == "greater_equal":
        return REPRODUCED if lo >= 0 else CONTRADICTED if hi < 0 else INCONCLUSIVE
    if direction in ("less", "decreasing"):
        return REPRODUCED if hi < 0 else CONTRADICTED if lo > 0 else INCONCLUSIVE
    if direction == "increasing":
        return REPRODUCED if lo > 0 else CONTRADICTED if hi < 0 else INCONCLUSIVE
    raise ValueError(direction)


def _pairs(runs, q, c, values) -> tuple[np.ndarray, np.ndarray, list]:
    """Values of methods a and b, matched by seed."""
    m = method_of(runs)
    seeds = runs["params.seed"].astype(str)
    va = {
        s: values(rid) for s, rid in zip(seeds[m == c.a], runs.loc[m == c.a, "run_id"], strict=True)
    }
    vb = {
        s: values(rid) for s, rid in zip(seeds[m == c.b], runs.loc[m == c.b, "run_id"], strict=True)
    }
    common = sorted(set(va) & set(vb), key=lambda s: (len(s), s))
    return (
        np.array([va[s] for s in common], float),
        np.array([vb[s] for s in common], float),
        common,
    )


def judge(
    c: claims_mod.Claim, runs: pd.DataFrame, store: Store, q: pd.DataFrame, group: str
) -> Verdict:
    qi = q.set_index("run_id")
    m = method_of(runs)
    if c.kind == "paired":
        if c.per == "alpha":
            al = quantities.alphas(runs.iloc[0]) if len(runs) else []
            a, b, seeds = _pairs(runs, q, c, lambda rid: quantities.robust(store, rid, al))
            if len(seeds) == 0:
                return Verdict(c, group, INCONCLUSIVE, "no seed has both methods", "")
            per = [stats.paired(a[:, j], b[:, j]) for j in range(len(al))]
            ok = [_sign(*p["ci"], c.direction) for p in per]
            frac_ok = ok.count(REPRODUCED) / len(ok)
            frac_bad = ok.count(CONTRADICTED) / len(ok)
            v = (
                REPRODUCED
                if frac_ok >= c.share
                else CONTRADICTED
                if frac_bad > 1 - c.share
                else INCONCLUSIVE
            )
            overall = stats.paired(np.nanmean(a, axis=1), np.nanmean(b, axis=1))
            ours = (
                f"{c.a}−{c.b} holds at {ok.count(REPRODUCED)}/{len(al)} alphas, is reversed "
                f"at {ok.count(CONTRADICTED)}; mean over alphas {_fmt(overall['mean'])} "
                f"CI {_ci(overall['ci'])}, n={overall['n']} pairs, "
                f"Wilcoxon p={_fmt(overall['p'])}, "
                f"bootstrap seed {overall['seed']}"
            )
            return Verdict(
                c,
                group,
                v,
                ours,
                f"{c.direction} at ≥ {c.share:.0%} of alphas",
                numbers={"per_alpha": per, "alphas": al, "overall": overall},
            )
        a, b, seeds = _pairs(runs, q, c, lambda rid: qi.at[rid, c.metric])
        if len(seeds) == 0:
            return Verdict(c, group, INCONCLUSIVE, "no seed has both methods", "")
        p = stats.paired(a, b)
        v = _sign(*p["ci"], c.direction) if p["n"] >= 2 else INCONCLUSIVE
        ours = (
            f"mean {c.a}−{c.b} = {_fmt(p['mean'])}, 95% CI {_ci(p['ci'])}, n={p['n']} pairs, "
            f"Wilcoxon p={_fmt(p['p'])}; P({c.a}>{c.b}) = {_fmt(p['p_improve'])} "
            f"CI {_ci(p['p_improve_ci'])}; IQM {c.a} {_fmt(p['iqm_a'])}, {c.b} "
            f"{_fmt(p['iqm_b'])}; bootstrap seed {p['seed']}"
        )
        return Verdict(c, group, v, ours, f"{c.a} {c.direction.replace('_', ' ')} {c.b}", numbers=p)
    sub = qi.loc[runs.loc[m == c.method, "run_id"]]
    if c.kind == "count":
        n = len(sub)
        if n == 0:
            return Verdict(c, group, INCONCLUSIVE, f"no {c.method} runs", _paper_count(c))
        k = int(sub.eval(c.condition).fillna(False).astype(bool).sum())
        cnt = stats.count(k, n)
        pk, pn = c.paper["k"], c.paper["n"]
        p0 = pk / pn
        pf = stats.fisher(k, n, pk, pn)
        lo, hi = cnt["ci"]
        inside = lo - 1e-12 <= p0 <= hi + 1e-12
        if pf < ALPHA:
            v = CONTRADICTED
        elif inside and hi - lo <= COUNT_MAX_WIDTH:
            v = REPRODUCED
        else:
            v = INCONCLUSIVE
        ours = (
            f"{k}/{n} = {_fmt(cnt['p_hat'])}, Clopper–Pearson 95% {_ci(cnt['ci'])}; "
            f"Fisher's exact vs paper p={_fmt(pf)}"
        )
        other = {"td": "rg", "rg": "td"}.get(c.method)
        if other is not None and (m == other).any():
            mc = _mcnemar(runs, qi, c, other)
            if mc is not None:
                cnt["mcnemar"] = mc
                ours += (
                    f"; vs {other} on the same seeds: {mc['a_only']} only {c.method}, "
                    f"{mc['b_only']} only {other} (n={mc['n']}), exact McNemar p={_fmt(mc['p'])}"
                )
        return Verdict(c, group, v, ours, _paper_count(c), numbers={**cnt, "fisher_p": pf})
    if c.kind == "value":
        if c.condition and len(sub):
            sub = sub[sub.eval(c.condition).fillna(False).astype(bool)]
        x = sub[c.metric].to_numpy(float) if len(sub) else np.zeros(0)
        target = c.paper
        if c.scale == "log10":
            x = np.log10(np.abs(x[x != 0]))
            target = math.log10(c.paper)
        t = stats.mean_t(x)
        lo, hi = t["ci"]
        matched = lo <= target <= hi
        v = INCONCLUSIVE if t["n"] < 2 else REPRODUCED if matched else CONTRADICTED
        unit = "log10 " if c.scale else ""
        ours = f"{unit}mean {_fmt(t['mean'])}, t 95% CI {_ci(t['ci'])}, n={t['n']}"
        if c.condition:
            ours += f" (runs where {c.condition})"
        return Verdict(c, group, v, ours, f"{unit}{_fmt(target)}", numbers=t)
    # trend
    col = c.metric if c.metric in ("reward", "loss") else f"{c.metric}_trend"
    x = sub[col].to_numpy(float) if col in sub else np.zeros(0)
    x = x[np.isfinite(x)]
    t = stats.mean_t(x)
    pw = math.nan
    if x.size >= 2 and np.any(x != 0):
        from scipy.stats import wilcoxon

        pw = float(wilcoxon(x, zero_method="zsplit").pvalue)
    v = _sign(*t["ci"], c.direction) if t["n"] >= 2 else INCONCLUSIVE
    ours = (
        f"late−early half mean {_fmt(t['mean'])}, t 95% CI {_ci(t['ci'])}, n={t['n']}, "
        f"Wilcoxon p={_fmt(pw)}"
    )
    return Verdict(c, group, v, ours, c.direction, numbers={**t, "p": pw})


def _mcnemar(runs, qi, c, other):
    """The count's condition for `c.method` vs `other`, paired by seed (exact McNemar)."""
    m = method_of(runs)
    seed = runs["params.seed"].astype(str)
    hold = qi.eval(c.condition).fillna(False).astype(bool)
    x = dict(zip(seed[m == c.method], hold.loc[runs.loc[m == c.method, "run_id"]], strict=True))
    y = dict(zip(seed[m == other], hold.loc[runs.loc[m == other, "run_id"]], strict=True))
    common = sorted(set(x) & set(y))
    if not common:
        return None
    return stats.mcnemar_exact([x[s] for s in common], [y[s] for s in common])


def _paper_count(c) -> str:
    return f"{c.paper['k']}/{c.paper['n']}"


def all_verdicts(store: Store, claim_list=None) -> tuple[list[Verdict], dict[str, pd.DataFrame]]:
    """Every claim's verdict per group, and the per-run quantities of each group."""
    claim_list = claim_list if claim_list is not None else claims_mod.load()
    fin = finished(store)
    out: list[Verdict] = []
    qs: dict[str, pd.DataFrame] = {}
    grs = groups(fin)
    for g, runs in grs:
        qs[g] = quantities.per_run(store, runs)
    for c in claim_list:
        judged = False
        for g, runs in grs:
            r = select(runs, c)
            if r.empty:
                continue
            judged = True
            out.append(judge(c, r, store, qs[g], g))
        if not judged:
            out.append(
                Verdict(c, "—", NOT_RUN, f"no finished runs; run `{command(c.experiment)}`", "")
            )
    return out, qs
