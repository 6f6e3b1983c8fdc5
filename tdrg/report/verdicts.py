"""A verdict per claim of conf/claims.yaml and group of runs (docs/report.md states the rules).

A claim applies to every group whose config is its experiment's (groups.py); the rule of its
kind (stats.py) decides it; Holm's correction over every test of the report (each claim's
test for it and its test against it, every group) guards the family; conjunctions combine
their parts' verdicts at one code version.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from tdrg.report import claims as claims_mod
from tdrg.report import groups as groups_mod
from tdrg.report import power, quantities, stats
from tdrg.report.power import command
from tdrg.report.query import Store
from tdrg.report.stats import CALIBRATED, CONTRADICTED, INCONCLUSIVE, NOT_RUN, REPRODUCED
from tdrg.tracking.names import TAG_METHOD, column

__all__ = [
    "REPRODUCED",
    "CONTRADICTED",
    "INCONCLUSIVE",
    "NOT_RUN",
    "CALIBRATED",
    "Verdict",
    "all_verdicts",
    "tally",
]


@dataclass
class Verdict:
    claim: claims_mod.Claim
    group: str
    verdict: str
    ours: str
    paper: str
    reason: str = ""
    """Why a row is inconclusive (or why Holm turned a contradiction into inconclusive)."""
    excluded: str = ""
    """How many runs were left out of this row and why."""
    needs: str = ""
    """Inconclusive rows: the n at which the test has 80 % power, and the command."""
    group_key: str = ""
    version: str = ""
    aliases: tuple[str, ...] = ()
    """Other versions the group also belongs to (`versions`): a conjunction at one of them
    takes this row as its part."""
    decision: stats.Decision | None = None
    values: list[float] = field(default_factory=list)
    """Per-run values of a value claim (the page's strip)."""
    band: tuple[float, float] | None = None
    target: float | None = None
    p_holm: float = math.nan
    """Holm-adjusted p of the test against the claim (over the report's family)."""
    p_holm_rep: float = math.nan
    """Holm-adjusted p of the test for the claim."""
    error: str = ""
    """Pairing errors (a duplicate seed, an init fingerprint mismatch): shown on the row."""
    met: tuple[int, int] | None = None
    """A conditioned value claim: (runs that meet the condition, the method's runs)."""
    scale: str = "quick"
    """The group's training scale (the scale a "needs N trials" command runs at)."""
    study: str = ""
    """The confirmatory study whose planned runs the group holds ("" for exploratory rows)."""
    would: str = ""
    """A calibrated row: the verdict its test would give (shown, never tallied)."""
    replicates: str = ""
    """A study row whose claim an earlier declared study already judged: that study's name (its
    verdict decides the claim; this one is a replication beside it, so no loop of studies can
    stop at the first reproduction)."""


def fmt(x) -> str:
    """A number as the page prints it; "—" where there is none (too few runs for a statistic:
    the row's reason says why), never "nan"."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    a = abs(x)
    return f"{x:.3g}" if a == 0 or 1e-3 <= a < 1e5 else f"{x:.2e}"


def fmt_ci(ci) -> str:
    return f"[{fmt(ci[0])}, {fmt(ci[1])}]"


def method_of(runs: pd.DataFrame) -> pd.Series:
    return runs[column(TAG_METHOD)].fillna(runs.get("params.method.name"))


def select(runs: pd.DataFrame, c: claims_mod.Claim) -> pd.DataFrame:
    second = runs.apply(groups_mod.stage, axis=1) == "second" if len(runs) else runs.index == 0
    stage = c.select.get("stage")
    if stage == "second":
        return runs[second]
    if stage == "first":
        return runs[~second]
    return runs


def pairs(runs: pd.DataFrame, a: str, b: str) -> tuple[list[tuple[str, str, str]], list[str]]:
    """[(seed, run of a, run of b)] matched on seed and init fingerprint; the errors found
    (a seed with two runs of one method; a pair whose init fingerprints differ: left out)."""
    m = method_of(runs)
    seed = runs["params.seed"].astype(str)
    fp = runs.get("params.init_fingerprint", pd.Series("", index=runs.index)).fillna("")
    errors, by = [], {}
    for meth in (a, b):
        sub = runs[m == meth]
        dup = seed[m == meth][seed[m == meth].duplicated(keep=False)]
        for s in sorted(set(dup), key=lambda s: (len(s), s)):
            errors.append(f"seed {s} has {int((dup == s).sum())} {meth} runs (left out)")
        by[meth] = {
            seed[i]: (rid, fp[i])
            for i, rid in zip(sub.index, sub["run_id"], strict=True)
            if seed[i] not in set(dup)
        }
    out = []
    for s in sorted(set(by[a]) & set(by[b]), key=lambda s: (len(s), s)):
        (ra, fa), (rb, fb) = by[a][s], by[b][s]
        if fa and fb and fa != fb:
            errors.append(f"seed {s}: init_fingerprint {a} {fa} ≠ {b} {fb} (pair left out)")
            continue
        out.append((s, ra, rb))
    return out, errors


def _paper(c: claims_mod.Claim) -> str:
    if c.kind == "value":
        tol = f"± {c.log_tol} decades" if c.scale == "log10" else f"± {fmt(c.tol)}"
        return f"about {fmt(c.paper)} ({tol})"
    if c.kind in ("rate", "all", "typical"):
        p = c.paper
        if c.kind == "typical":
            return "one example shown" if p["n"] == 1 else f"{p['k']}/{p['n']} (most)"
        return f"{p['k']}/{p['n']} (all)" if c.kind == "all" else f"{p['k']}/{p['n']}"
    if c.kind == "paired":
        flip = c.b == "td"  # shown as TD − RG (_shown_order): the direction turns round
        a, b = (c.b, c.a) if flip else (c.a, c.b)
        direction = {"greater": "less", "less": "greater"}.get(c.direction, c.direction)
        d = (direction if flip else c.direction).replace("_", " ")
        extra = f" (margin {fmt(c.margin)})" if c.margin else f" (SESOI {fmt(c.sesoi_value)})"
        return f"median {a.upper()} − {b.upper()}: {d}{extra}" + (
            " on log10" if c.scale == "log10" else ""
        )
    if c.kind == "joint":
        parts = " and ".join(f"{e['metric']} {e['direction']}" for e in c.events)
        return f"{c.a} vs {c.b}, pair by pair: {parts}; in more than {fmt(c.sesoi_value)} of pairs"
    if c.kind == "association":
        return (
            f"Spearman rho({c.metric}, {c.outcome}) {'> 0' if c.direction == 'greater' else '< 0'}"
        )
    if c.kind == "mcnemar":
        return f"{c.a} more often than {c.b}: {c.condition}"
    if c.kind == "trend":
        return c.direction
    return "all of " + ", ".join(c.of)


def _unlogged(q: pd.DataFrame, cond: str) -> list[str]:
    """The final metrics a condition reads that none of the runs `q` has (their code did not
    log them yet)."""
    names = set(re.findall(r"[A-Za-z_]\w*", cond)) & set(claims_mod.FINAL_METRICS)
    return sorted(n for n in names if len(q) and (n not in q or q[n].isna().all()))


def _holds(q: pd.DataFrame, cond: str) -> pd.Series:
    return q.eval(cond).fillna(False).astype(bool) if len(q) else pd.Series(dtype=bool)


def _not_counted(g: groups_mod.Group) -> list[str]:
    """The row's note on the group's runs left out of every statistic."""
    nx = 0 if g.excluded is None else len(g.excluded)
    if not nx:
        return []
    st = g.excluded["status"].value_counts()
    return [
        f"{nx} not counted ({', '.join(f'{k} {n}' for k, n in st.items())}: not FINISHED, "
        "not diverged, or repeated)"
    ]


@dataclass
class _Row:
    """What one claim kind's rule reads: the claim, the selected runs, their quantities, the
    diverged runs among them; and what it writes: the verdict row, the exclusion notes."""

    c: claims_mod.Claim
    runs: pd.DataFrame
    q: pd.DataFrame
    div: set[str]
    v: Verdict
    excl: list[str]


def _pair_values(r: _Row, metric: str, scale: str) -> tuple[np.ndarray, np.ndarray]:
    """The finite values of `metric` (log10 |x| on the log scale) of a and of b, pair by pair;
    the pairs without one go on the row."""
    ra, rb = _paired_runs(r)
    q = r.q
    xa, xb = q.loc[ra, metric].to_numpy(float), q.loc[rb, metric].to_numpy(float)
    if scale == "log10":
        with np.errstate(divide="ignore", invalid="ignore"):
            xa, xb = np.log10(np.abs(xa)), np.log10(np.abs(xb))
    ok = np.isfinite(xa) & np.isfinite(xb)
    bad = [(a, b) for (a, b), k in zip(zip(ra, rb, strict=True), ok, strict=True) if not k]
    if bad:
        nd = sum(1 for a, b in bad if a in r.div or b in r.div)
        r.excl.append(
            f"{len(bad)} pairs without a finite {metric}"
            + (f" ({nd} with a diverged run)" if nd else "")
        )
    return xa[ok], xb[ok]


def _paired(r: _Row) -> stats.Decision:
    """A vs B on shared inits: the exact sign test of the median difference, against the
    claim's SESOI."""
    c, v = r.c, r.v
    xa, xb = _pair_values(r, c.metric, c.scale)
    d = stats.paired(xa, xb, c.direction, c.margin or 0.0, c.sesoi_value)
    n = d.numbers
    unit = "log10 " if c.scale == "log10" else ""
    a, b, shown = _shown_order(c, xa, xb)
    diff = stats.describe_differences(shown) if len(shown) else n
    v.ours = (
        f"{unit}{a.upper()}−{b.upper()} median {fmt(diff['median'])}, mean {fmt(diff['mean'])} "
        f"(t 95% {fmt_ci(diff['ci'])}), P({a.upper()}>{b.upper()}) "
        f"{fmt(diff['p_improve'])}, n={n['n']} pairs; "
        f"sign test p={fmt(d.p_reproduce)}, below SESOI p={fmt(d.p_contradict)}"
    )
    if n.get("trivial"):  # judge() copies the decision's reason onto the row
        d.reason = (
            f"the effect is real (p={fmt(d.p_reproduce)}) but significantly below the SESOI "
            f"{fmt(c.sesoi_value)} (p={fmt(d.p_contradict)})"
        )
    return d


def _shown_order(c: claims_mod.Claim, xa: np.ndarray, xb: np.ndarray):
    """The page's one sign convention, TD − RG (TD first wherever TD is a side): (first,
    second, the differences first − second)."""
    if c.b == "td":
        return c.b, c.a, np.asarray(xb, float) - np.asarray(xa, float)
    return c.a, c.b, np.asarray(xa, float) - np.asarray(xb, float)


def _joint(r: _Row) -> stats.Decision:
    """Every event on the same pair: the count of pairs showing all of them against the
    claim's share."""
    c = r.c
    ra, rb = _paired_runs(r)
    cols = []
    fin = np.ones(len(ra), bool)
    for e in c.events:
        xa, xb = r.q.loc[ra, e["metric"]].to_numpy(float), r.q.loc[rb, e["metric"]].to_numpy(float)
        if e.get("scale") == "log10":
            with np.errstate(divide="ignore", invalid="ignore"):
                xa, xb = np.log10(np.abs(xa)), np.log10(np.abs(xb))
        fin &= np.isfinite(xa) & np.isfinite(xb)
        cols.append(xa < xb if e["direction"] == "less" else xa > xb)
    if (~fin).sum():
        r.excl.append(f"{int((~fin).sum())} pairs without every value finite")
    ev = np.stack(cols, axis=1)[fin] if cols else np.zeros((0, 0), bool)
    d = stats.joint(ev, c.sesoi_value)
    n = d.numbers
    each = ", ".join(
        f"{e['metric']} {e['direction']} {k}/{n['n']}"
        for e, k in zip(c.events, n["each"], strict=False)
    )
    r.v.ours = (
        f"{n['k']}/{n['n']} pairs show every event ({each}); one-sided 95% bounds on the "
        f"share [{fmt(n['lower'])}, {fmt(n['upper'])}] (rule: vs {fmt(c.sesoi_value)})"
    )
    return d


def _per_alpha(r: _Row) -> stats.Decision:
    """A above B at almost all alphas > 0, pair by pair; the pairs counted by the claim's rule
    (all: exceptions below 0.2; typical: most pairs)."""
    c = r.c
    ra, rb = _paired_runs(r)
    cols = quantities.noisy_columns(r.q)
    xa, xb = r.q.loc[ra, cols].to_numpy(float), r.q.loc[rb, cols].to_numpy(float)
    has = (np.isfinite(xa) & np.isfinite(xb)).any(axis=1) if cols else np.zeros(len(ra), bool)
    if (~has).sum():
        r.excl.append(f"{int((~has).sum())} pairs without a finite reward at any alpha > 0")
    hit = stats.almost_all(xa[has], xb[has]) if cols else np.zeros(0, bool)
    k, n = int(hit.sum()), int(hit.size)
    d = stats.all_or_none(n - k, n) if c.rule == "all" else stats.typical(k, n)
    bounds = (
        f"exceptions {n - k}, one-sided 95% bounds on their rate [{fmt(d.numbers.get('lower'))},"
        f" {fmt(d.numbers.get('upper'))}] (rule: < {stats.EXCEPTION_BOUND})"
        if c.rule == "all"
        else f"bounds on the share [{fmt(d.numbers.get('lower'))}, "
        f"{fmt(d.numbers.get('upper'))}] (rule: vs 0.5)"
    )
    r.v.ours = (
        f"{k}/{n} pairs with {c.a} above {c.b} at ≥ {stats.ALMOST:.0%} of the {len(cols)} "
        f"alphas > 0; {bounds}"
    )
    return d


def _association(r: _Row) -> stats.Decision:
    """Within the group, every run: Spearman's rho of metric and outcome, permutation test."""
    c, q = r.c, r.q.loc[list(r.runs["run_id"])]
    x, y = q[c.metric].to_numpy(float), q[c.outcome].to_numpy(float)
    if c.scale == "log10":
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.log10(np.abs(x))
    ok = np.isfinite(x) & np.isfinite(y)
    if (~ok).sum():
        r.excl.append(f"{int((~ok).sum())} runs without a finite {c.metric} and {c.outcome}")
    d = stats.association(x[ok], y[ok], c.direction)
    n = d.numbers
    unit = "log10 " if c.scale == "log10" else ""
    r.v.ours = (
        f"Spearman rho({unit}{c.metric}, {c.outcome}) {fmt(n['rho'])}, Fisher-z 95% "
        f"{fmt_ci(n.get('ci', (math.nan, math.nan)))}, n={n['n']} runs (every method); "
        f"permutation p={fmt(d.p_reproduce)} (reverse {fmt(d.p_contradict)})"
    )
    return d


def _paired_runs(r: _Row) -> tuple[list[str], list[str]]:
    """The runs of a and of b, pair by pair; pairing errors go on the row."""
    prs, errors = pairs(r.runs, r.c.a, r.c.b)
    r.v.error = "; ".join(errors)
    return [p[1] for p in prs], [p[2] for p in prs]


def _mcnemar(r: _Row) -> stats.Decision:
    """A binary outcome more often under A than B on shared inits: exact McNemar."""
    c, v = r.c, r.v
    ra, rb = _paired_runs(r)
    hold = _holds(r.q, c.condition)
    fx = [_fails(c, x, r.div, hold) for x in ra]
    fy = [_fails(c, x, r.div, hold) for x in rb]
    ok = [x is not None and y is not None for x, y in zip(fx, fy, strict=True)]
    if not all(ok):
        r.excl.append(f"{ok.count(False)} pairs with an excluded diverged run")
    x = np.array([a for a, k in zip(fx, ok, strict=True) if k], bool)
    y = np.array([b for b, k in zip(fy, ok, strict=True) if k], bool)
    d = stats.mcnemar(x, y, c.sesoi_value)
    n = d.numbers
    v.ours = (
        f"{c.a} {n['a_k']}/{n['n']}, {c.b} {n['b_k']}/{n['n']} on the same inits; "
        f"only {c.a} {n['a_only']}, only {c.b} {n['b_only']}; exact McNemar one-sided "
        f"p={fmt(d.p_reproduce)}; 95% upper bound on the difference of shares "
        f"{fmt(n.get('upper'))} (SESOI {fmt(c.sesoi_value)}, p={fmt(d.p_contradict)})"
    )
    return d


def _method_runs(r: _Row) -> list[str]:
    """The run ids of the claim's method."""
    return list(r.runs.loc[method_of(r.runs) == r.c.method, "run_id"])


def _measured(r: _Row) -> tuple[np.ndarray, float | None, float | None]:
    """A value or trend claim's finite per-run numbers (log10 for a log value claim), with
    its target and tolerance; the runs left out go on the row."""
    c = r.c
    rids = _method_runs(r)
    qq = r.q.loc[rids]
    if c.condition:
        qq = qq[_holds(qq, c.condition)]
    # a trend reads the quantity's late-minus-early change: `<metric>_trend`, or the metric
    # itself where it is one already (reward, loss, V_goal_trend)
    whole = c.kind == "value" or c.metric in ("reward", "loss") or c.metric.endswith("_trend")
    col = c.metric if whole else f"{c.metric}_trend"
    x = qq[col].to_numpy(float) if col in qq else np.full(len(qq), np.nan)
    target, tol = c.paper, c.tol
    if c.kind == "value" and c.scale == "log10":
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.log10(np.abs(x))
        target, tol = math.log10(abs(c.paper)), c.log_tol
    fin = np.isfinite(x)
    ndiv = sum(1 for i in qq.index if i in r.div)
    if (~fin).sum():
        r.excl.append(
            f"{int((~fin).sum())} runs without a finite {col}"
            + (f" ({ndiv} diverged)" if ndiv else "")
        )
    if c.condition:
        r.excl.append(f"{len(rids) - len(qq)} {c.method} runs where not ({c.condition})")
        r.v.met = (len(qq), len(rids))
    return x[fin], target, tol


def _value(r: _Row) -> stats.Decision:
    """About X: equivalence within the claim's band."""
    c, v = r.c, r.v
    x, target, tol = _measured(r)
    unit = "log10 " if c.scale == "log10" else ""
    d = stats.equivalence(x, target, tol)
    n = d.numbers
    v.values, v.band, v.target = [float(t) for t in x], (target - tol, target + tol), target
    none = (math.nan, math.nan)
    v.ours = (
        f"{unit}mean {fmt(n.get('mean'))}, 90% {fmt_ci(n.get('ci90', none))}, "
        f"95% {fmt_ci(n.get('ci95', none))}, n={n['n']}; band "
        f"{fmt_ci(v.band)}"
    )
    return d


def _trend(r: _Row) -> stats.Decision:
    """A change over training: late minus early half, the exact sign test of the median."""
    c = r.c
    x, _, _ = _measured(r)
    d = stats.trend(x, c.direction, c.sesoi_value)
    n = d.numbers
    what = "log10 loss" if c.metric == "loss" else c.metric
    r.v.ours = (
        f"late−early half of {what}: mean {fmt(n['mean'])}, t 95% {fmt_ci(n['ci'])}, "
        f"median {fmt(n['median'])}, n={n['n']}; sign test p={fmt(d.p_reproduce)}"
    )
    return d


def _count(r: _Row) -> tuple[int, int]:
    """(k runs that meet the condition, n runs counted) of a rate, all or typical claim; the
    diverged runs' rule goes on the row."""
    c = r.c
    rids = _given(r, _method_runs(r))
    unlogged = _unlogged(r.q.loc[rids], c.condition)
    if unlogged:  # code older than the metric: judged on none, not counted as failing it
        r.excl.append(f"{', '.join(unlogged)} not logged by these runs' code version")
        return 0, 0
    hold = _holds(r.q.loc[rids], c.condition)
    got = [_fails(c, x, r.div, hold) for x in rids]
    k = sum(1 for t in got if t)
    n_all = sum(1 for t in got if t is not None)
    nd = sum(1 for x in rids if x in r.div)
    if nd:
        rule = {"fail": "count as not meeting it", "meet": "count as meeting it"}
        r.excl.append(
            f"{nd} diverged runs {rule.get(c.failed, 'left out')}"
            if c.failed != "exclude"
            else f"{nd} diverged runs left out"
        )
    return k, n_all


def _given(r: _Row, rids: list[str]) -> list[str]:
    """The runs a count claim counts: all of the method's, or those meeting `given` (diverged
    runs left out there: their values are unknown); the rest go on the row."""
    c = r.c
    if not c.given:
        return rids
    hold = _holds(r.q.loc[rids], c.given)
    keep = [x for x in rids if x not in r.div and bool(hold.get(x, False))]
    nd = sum(1 for x in rids if x in r.div)
    r.excl.append(
        f"{len(rids) - len(keep)} {c.method} runs where not ({c.given})"
        + (f", {nd} of them diverged" if nd else "")
    )
    r.v.met = (len(keep), len(rids))
    return keep


def _condition_note(r: _Row) -> None:
    if r.c.condition:
        r.v.ours += f" — condition: {r.c.condition}"
    if r.c.given:
        r.v.ours += f", over the runs where {r.c.given}"


def _rate(r: _Row) -> stats.Decision:
    """k of n against the paper's k of n (Newcombe's interval on the difference)."""
    k, n_all = _count(r)
    d = stats.rate(k, n_all, r.c.paper["k"], r.c.paper["n"])
    n = d.numbers
    r.v.ours = f"{k}/{n_all}" + (
        f"; ours − paper {fmt(n['diff'])}, Newcombe 90% {fmt_ci(n['ci90'])}, 95% "
        f"{fmt_ci(n['ci95'])} (band ±{stats.RATE_BAND})"
        if "diff" in n
        else ""
    )
    _condition_note(r)
    return d


def _all(r: _Row) -> stats.Decision:
    """Every run meets the condition: bounds on the exception rate."""
    k, n_all = _count(r)
    bound = stats.all_bound(r.c.paper["n"])
    d = stats.all_or_none(n_all - k, n_all, bound)
    n = d.numbers
    r.v.ours = (
        f"{k}/{n_all} meet it; {n_all - k} exceptions, one-sided 95% bounds on the "
        f"exception rate [{fmt(n.get('lower'))}, {fmt(n.get('upper'))}] "
        f"(rule: < {bound}, the tightest the paper's {r.c.paper['n']} of {r.c.paper['n']} "
        "rules out)"
        if bound != stats.EXCEPTION_BOUND
        else f"{k}/{n_all} meet it; {n_all - k} exceptions, one-sided 95% bounds on the "
        f"exception rate [{fmt(n.get('lower'))}, {fmt(n.get('upper'))}] "
        f"(rule: < {bound})"
    )
    _condition_note(r)
    return d


def _typical(r: _Row) -> stats.Decision:
    """The paper's one example as "most runs show it": bounds on the share."""
    k, n_all = _count(r)
    d = stats.typical(k, n_all)
    n = d.numbers
    r.v.ours = (
        f"{k}/{n_all} runs show it; one-sided 95% bounds on the share "
        f"[{fmt(n.get('lower'))}, {fmt(n.get('upper'))}] (rule: vs 0.5)"
    )
    _condition_note(r)
    return d


RULES = {
    "paired": _paired,
    "joint": _joint,
    "per_alpha": _per_alpha,
    "association": _association,
    "mcnemar": _mcnemar,
    "value": _value,
    "trend": _trend,
    "rate": _rate,
    "all": _all,
    "typical": _typical,
}
"""The rule of each judged claim kind (a conjunction combines its parts: `conjunctions`)."""


def judge(
    c: claims_mod.Claim,
    g: groups_mod.Group,
    q: pd.DataFrame,
    store: Store,
    calibrated: dict[str, tuple[str, ...]] | None = None,
) -> Verdict:
    """The claim's rule over the group's runs (q: the per-run quantities, indexed by run_id).
    Every claim is judged at every scale; a claim the group's scale was tuned on reads
    "calibrated", with what its test would say."""
    runs = select(g.runs, c)
    div = set(runs.loc[groups_mod.diverged(runs), "run_id"])
    ver, *aliases = versions(g)
    v = Verdict(c, g.label, INCONCLUSIVE, "", _paper(c), group_key=g.key, version=ver)
    v.aliases = tuple(aliases)
    v.scale = g.fields.get("scale", "quick")
    v.study = g.fields.get("study", "")
    row = _Row(c, runs, q, div, v, _not_counted(g))
    d = RULES[c.kind](row)
    v.decision = d
    v.verdict, v.reason = d.verdict, d.reason
    if c.id in (calibrated or {}).get(v.scale, ()):
        v.would, v.verdict = d.verdict, CALIBRATED
        v.reason = (
            f"{v.scale} scale was tuned on this quantity (claims.yaml `calibrated:`): its test "
            f"would read {d.verdict}, which the tuning chose; not a test of the paper"
        )
    v.excluded = "; ".join(e for e in row.excl if not e.startswith("0 ")) or "none"
    return v


def _fails(c, rid: str, div: set[str], hold: pd.Series) -> bool | None:
    """Does run rid meet the claim's condition? A diverged run: per the claim's `failed`
    rule (fail: no; meet: yes; exclude: None)."""
    if rid in div:
        return {"fail": False, "meet": True}.get(c.failed)
    return bool(hold.get(rid, False))


def version(g: groups_mod.Group) -> str:
    """'quick scale · 5ad4066ac989', + ' · seed base 1000' where the runs were swept from a base
    other than their preset's default: the runs a conjunction combines share it, so parts run
    on each preset's own default seeds combine, as do parts all run from one `--seed-base`."""
    return versions(g)[0]


def versions(g: groups_mod.Group) -> tuple[str, ...]:
    """The group's version, then the one alias a group on its preset's default seeds also has:
    'seed base N' for that default N, so `--seed-base N` equal to one preset's default still
    finds that preset's runs (the same seeds) beside the other parts run from N."""
    f = g.fields
    base = f.get("seeds", "0")
    presets = g.experiments or ([f["preset"]] if f.get("preset") else [])
    default = {groups_mod.preset_seed_base(e) for e in presets} or {"0"}
    head = f"{f['scale']} scale · {groups_mod.short(f['code'])}"
    if base == groups_mod.POOLED:
        return (head,)
    if base in default:
        return (head, f"{head} · seed base {base}")
    return (f"{head} · seed base {base}",)


EXPLORATORY = "exploratory"
"""The family of every row outside a confirmatory study."""


def family_of(v: Verdict) -> str:
    """A row's Holm family: its confirmatory study's name, else EXPLORATORY."""
    return v.study or EXPLORATORY


def apply_holm(vs: list[Verdict]) -> dict[str, int]:
    """Holm over each family (a confirmatory study's rows; every other row): the test for
    and the test against each judged row of every group in it (conjunctions combine their
    parts and add none; calibrated rows test nothing). A verdict stands only when its adjusted
    p is below 5 %. Returns the family's tests per group."""
    fam: dict[str, int] = {}
    for name in sorted({family_of(v) for v in vs}):
        fam.update(_holm_family([v for v in vs if family_of(v) == name]))
    return fam


def _holm_family(vs: list[Verdict]) -> dict[str, int]:
    rows = [
        v
        for v in vs
        if v.decision is not None and v.claim.kind != "conjunction" and v.verdict != CALIBRATED
    ]
    p = [x for r in rows for x in (r.decision.p_reproduce, r.decision.p_contradict)]
    adj = stats.holm(p)
    size = int(np.isfinite(np.asarray(p, float)).sum())
    fam: dict[str, int] = {}
    for i, r in enumerate(rows):
        r.p_holm_rep, r.p_holm = float(adj[2 * i]), float(adj[2 * i + 1])
        fam[r.group_key] = fam.get(r.group_key, 0) + int(
            np.isfinite(np.asarray(p[2 * i : 2 * i + 2], float)).sum()
        )
        _after_holm(r, size)
    return fam


def _after_holm(r: Verdict, size: int) -> None:
    """A decided row's verdict from its adjusted p-values, with the rules' precedence (the test
    against wins where both reject); a verdict that falls says so with both p-values."""
    if r.verdict not in (REPRODUCED, CONTRADICTED):
        return
    raw, a = {
        REPRODUCED: (r.decision.p_reproduce, r.p_holm_rep),
        CONTRADICTED: (r.decision.p_contradict, r.p_holm),
    }[r.verdict]
    if r.p_holm < stats.ALPHA:
        new = CONTRADICTED
    elif r.p_holm_rep < stats.ALPHA:
        new = REPRODUCED
    else:
        new = INCONCLUSIVE
    if new != r.verdict:
        r.reason = (
            f"{r.verdict} alone (p={fmt(raw)}) but not after Holm over its family's "
            f"{size} tests (adjusted p={fmt(a)})"
            + (": the test for it stands" if new == REPRODUCED else "")
        )
        r.verdict = new


def family_size(fam: dict[str, int]) -> int:
    """The number of tests in the report's Holm families, all together."""
    return sum(fam.values())


def conjunctions(c: claims_mod.Claim, vs: list[Verdict]) -> list[Verdict]:
    """Rows of a conjunction: per code version, its parts' final verdicts combined."""
    parts = {i: [v for v in vs if v.claim.id == i and v.verdict != NOT_RUN] for i in c.of}
    out = []
    for ver in sorted({v.version for rows in parts.values() for v in rows}):
        rows = {i: [v for v in r if ver == v.version or ver in v.aliases] for i, r in parts.items()}
        missing = [i for i, r in rows.items() if len(r) != 1]
        v = Verdict(c, ver, INCONCLUSIVE, "", _paper(c), version=ver, group_key=f"conj:{ver}")
        v.study = next((r[0].study for r in rows.values() if len(r) == 1), "")
        scales = sorted({r[0].scale for r in rows.values() if len(r) == 1})
        v.scale = " + ".join(scales) if scales else v.scale  # its parts' scale, not a default
        if missing:
            v.ours = "; ".join(f"{i}: {len(rows[i])} judged groups" for i in missing)
            v.reason = f"each part needs exactly one judged group at this version ({missing[0]})"
        elif off := [i for i in c.of if rows[i][0].verdict == CALIBRATED]:
            v.verdict = CALIBRATED
            v.ours = "; ".join(f"{i}: {rows[i][0].verdict}" for i in c.of)
            v.reason = f"a part is calibrated at this scale ({', '.join(off)})"
        else:
            ds = []
            for i in c.of:
                r = rows[i][0]
                p_rep = r.p_holm_rep if math.isfinite(r.p_holm_rep) else r.decision.p_reproduce
                ds.append(stats.Decision(r.verdict, p_reproduce=p_rep, p_contradict=r.p_holm))
            d = stats.conjunction(ds)
            v.decision, v.verdict, v.reason = d, d.verdict, d.reason
            v.ours = "; ".join(f"{i}: {rows[i][0].verdict}" for i in c.of)
            if v.verdict == INCONCLUSIVE:
                v.reason = "not every part is reproduced: " + ", ".join(
                    i for i in c.of if rows[i][0].verdict != REPRODUCED
                )
        out.append(v)
    return out


def all_verdicts(
    store: Store, claim_list=None, grs: list[groups_mod.Group] | None = None
) -> tuple[list[Verdict], dict[str, pd.DataFrame], list[groups_mod.Group], dict[str, int]]:
    """Every claim's verdict per group that it applies to (and a "not run" row where none),
    the per-run quantities of each group, the groups, and the tests each group adds to its
    Holm family. A confirmatory study's groups are judged by the claims its plan stored."""
    claim_list = claim_list if claim_list is not None else claims_mod.load()
    cal = claims_mod.calibrated()
    grs = grs if grs is not None else groups_mod.groups(store)
    qs = {g.key: quantities.per_run(store, g.runs).set_index("run_id") for g in grs}
    free = [g for g in grs if not _plan(store, g)]
    out = [v for c in claim_list if c.kind != "conjunction" for v in _judged(c, free, qs, store)]
    for g in grs:
        if plan := _plan(store, g):
            out += study_rows(plan, g, qs[g.key], store, cal)
    fam = apply_holm(out)
    _mark_replications(out, store.plans)
    for v in out:
        if v.verdict == INCONCLUSIVE:
            v.needs = power.needs_line(v)
    for c in claim_list:
        if c.kind == "conjunction":
            rows = conjunctions(c, out)
            out.extend(rows if rows else [not_run(c)])
    order = {c.id: i for i, c in enumerate(claim_list)}
    out.sort(key=lambda v: (v.study == "", order.get(v.claim.id, len(order))))
    return out, qs, grs, fam


def _mark_replications(vs: list[Verdict], plans: dict[str, dict]) -> None:
    """Per claim, the first declared study (by its plan's declaration time) decides; a later
    study's row of the same claim, at the same scale, is marked a replication of it."""
    when = {name: (p.get("declared", ""), name) for name, p in plans.items()}
    first: dict[tuple[str, str], str] = {}
    for v in sorted((v for v in vs if v.study in when), key=lambda v: when[v.study]):
        key = (v.claim.id, v.scale)
        if key in first and first[key] != v.study:
            v.replicates = first[key]
            v.reason = (v.reason + "; " if v.reason else "") + (
                f"a replication of study {first[key]}, whose verdict on this claim decides"
            )
        first.setdefault(key, v.study)


def _plan(store: Store, g: groups_mod.Group) -> dict | None:
    """The declared plan of the study whose runs the group holds (None: exploratory)."""
    return store.plans.get(g.fields.get("study", "")) if g.fields.get("study") else None


def study_rows(
    plan: dict, g: groups_mod.Group, q: pd.DataFrame, store: Store, cal: dict
) -> list[Verdict]:
    """The study group's rows, one per claim its plan stored for the group's experiments,
    judged by the claim as planned; every row says so when the claims file has changed since."""
    now = {c.id: c for c in claims_mod.load()}
    changed = plan.get("claims_sha256") != claims_mod.file_hash()
    rows = []
    for stored in plan["claims"]:
        c = claims_mod.from_plan(stored)
        if c.kind == "conjunction" or c.experiment not in g.experiments:
            continue
        if select(g.runs, c).empty:
            continue
        v = judge(c, g, q, store, cal)
        if changed:
            edited = now.get(c.id) != c
            v.excluded += "; claims.yaml changed after the plan" + (
                " (this claim too: judged as planned)" if edited else ""
            )
        rows.append(v)
    return rows


def _judged(
    c: claims_mod.Claim, grs: list[groups_mod.Group], qs: dict[str, pd.DataFrame], store: Store
) -> list[Verdict]:
    """The claim's row in every group of its experiment that has runs it selects; else one
    "not run" row."""
    cal = claims_mod.calibrated()
    rows = [
        judge(c, g, qs[g.key], store, cal)
        for g in grs
        if c.experiment in g.experiments and not select(g.runs, c).empty
    ]
    return rows or [not_run(c)]


def tally(vs: list[Verdict]) -> dict[str, int]:
    """How many rows have each verdict, by verdict name (the page's summary line, the console
    line and the logged report run all show this)."""
    counts: dict[str, int] = {}
    for v in vs:
        counts[v.verdict] = counts.get(v.verdict, 0) + 1
    return dict(sorted(counts.items()))


def not_run(c: claims_mod.Claim) -> Verdict:
    if c.kind == "conjunction":
        why = f"no part has a judged group yet: run each of {', '.join(c.of)} (their rows say how)"
        return Verdict(c, "—", NOT_RUN, why, _paper(c))
    why = f"no group has runs of this config; run `{command(c.experiment)}`"
    return Verdict(c, "—", NOT_RUN, why, _paper(c))


def as_row(v: Verdict) -> dict:
    """One row of verdicts.json (the report's and an exported study's)."""
    return {
        "claim": v.claim.id,
        "figure": v.claim.figure,
        "quote": v.claim.quote,
        "line": v.claim.line,
        "reading": v.claim.reading or v.claim.text,
        "group": v.group,
        "study": v.study,
        "scale": v.scale,
        "replicates": v.replicates,
        "would": v.would,
        "verdict": v.verdict,
        "ours": v.ours,
        "paper": v.paper,
        "reason": v.reason,
        "excluded": v.excluded,
        "needs": v.needs,
        "error": v.error,
    }
