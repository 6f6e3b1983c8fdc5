"""The report's decision rules and statistics (scipy.stats only; docs/report.md states each rule).

Each rule is a small pure function over arrays: the runs' values go in, a `Decision` comes out
(verdict, the reason when inconclusive, the p-values behind it and the numbers to print). The
`*_codes` functions are the same rules vectorised over a leading axis of replicates, which is
how tests/report/test_rules_simulated.py checks their error rates on simulated truths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

REPRODUCED, CONTRADICTED, INCONCLUSIVE, NOT_RUN, CALIBRATED = (
    "reproduced",
    "contradicted",
    "inconclusive",
    "not run",
    "calibrated",
)
"""CALIBRATED: a claim whose quantity the group's scale was tuned on (claims.yaml `calibrated:`):
its test is shown on the row (what it would read) but it is neither reproduced nor
contradicted, and it is no test of the report's family (the tuning chose its outcome)."""
REP, INC, CON = 1, 0, -1
"""Verdict codes of the vectorised rules."""
CODE = {REP: REPRODUCED, INC: INCONCLUSIVE, CON: CONTRADICTED}
ALPHA = 0.05
"""Every test's level: reproduced and contradicted each need a p below ALPHA after Holm's
correction over every test of the report (both directions of every claim)."""
LEVEL = 0.95
SEED = 20220101
"""Seed of every Monte Carlo draw (permutations of the association test, bootstraps)."""
N_PERMUTATIONS = 20000
"""Permutations of the association test (Monte Carlo, p = (1 + count) / (1 + draws))."""
MIN_PAIRS = 5
"""Below 5 pairs no exact one-sided test reaches 5 % (the smallest p is 2^-n = 1/16 at n = 4)."""
MIN_VALUE_N = 3
RATE_BAND = 0.15
"""Equivalence band of a rate claim: our proportion within ±0.15 of the paper's."""
EXCEPTION_BOUND = 0.2
"""An all-or-none claim holds when the exception rate is below 0.2, fails when above."""
TYPICAL_SHARE = 0.5
"""A "typical" claim (the paper's one example) holds when more than half the runs show it."""


@dataclass
class Decision:
    """A rule's answer: verdict, why (when inconclusive), the tests' p-values, the numbers."""

    verdict: str
    reason: str = ""
    p_reproduce: float = math.nan
    """p of the test whose rejection reproduces the claim."""
    p_contradict: float = math.nan
    """p of the test whose rejection contradicts it (Holm adjusts these within a group)."""
    numbers: dict = field(default_factory=dict)


def _decide(code: int, p_rep: float, p_con: float, reason: str, numbers: dict) -> Decision:
    v = CODE[int(code)]
    return Decision(v, reason if v == INCONCLUSIVE else "", float(p_rep), float(p_con), numbers)


# --- "about X": equivalence (TOST) ----------------------------------------------------------


def equivalence_codes(x: np.ndarray, target: float, tol: float) -> dict[str, np.ndarray]:
    """TOST over the last axis of x (all finite): reproduced iff the 90 % t-interval lies inside
    [target - tol, target + tol]; contradicted iff the 95 % interval misses the band; n < 3
    inconclusive."""
    x = np.asarray(x, float)
    n = x.shape[-1]
    m = x.mean(axis=-1)
    sd = x.std(axis=-1, ddof=1) if n > 1 else np.zeros_like(m)
    se = sd / math.sqrt(max(n, 1))
    lo_b, hi_b = target - tol, target + tol
    df = max(n - 1, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        p_low = np.where(se > 0, stats.t.sf((m - lo_b) / se, df), np.where(m > lo_b, 0.0, 1.0))
        p_high = np.where(se > 0, stats.t.cdf((m - hi_b) / se, df), np.where(m < hi_b, 0.0, 1.0))
        dist = np.maximum.reduce([m - hi_b, lo_b - m, np.zeros_like(m)])
        p_con = np.where(dist > 0, np.where(se > 0, 2 * stats.t.sf(dist / se, df), 0.0), 1.0).clip(
            0, 1
        )
    p_rep = np.maximum(p_low, p_high)
    code = np.where(p_rep < ALPHA, REP, np.where(p_con < ALPHA, CON, INC))
    if n < MIN_VALUE_N:
        code = np.zeros_like(code)
    t95 = stats.t.ppf(0.975, df)
    return {
        "code": code,
        "p_rep": p_rep,
        "p_con": p_con,
        "mean": m,
        "sd": sd,
        "ci95": (m - t95 * se, m + t95 * se),
        "ci90": (m - stats.t.ppf(0.95, df) * se, m + stats.t.ppf(0.95, df) * se),
    }


def equivalence(x, target: float, tol: float) -> Decision:
    """ "About `target`" with tolerance `tol` over the runs' values x (one per run)."""
    x = np.asarray(x, float)
    n = int(x.size)
    if n == 0:
        return Decision(INCONCLUSIVE, "no run has the value", numbers={"n": 0})
    r = equivalence_codes(x, target, tol)
    nums = {
        "n": n,
        "mean": float(r["mean"]),
        "sd": float(r["sd"]) if n > 1 else math.nan,
        "ci90": tuple(float(c) for c in r["ci90"]) if n > 1 else (math.nan, math.nan),
        "ci95": tuple(float(c) for c in r["ci95"]) if n > 1 else (math.nan, math.nan),
        "band": (target - tol, target + tol),
    }
    if n < MIN_VALUE_N:
        reason = f"too few runs (n = {n} < {MIN_VALUE_N})"
    else:
        reason = "the 90 % interval is not inside the band and the 95 % interval overlaps it"
    return _decide(int(r["code"]), r["p_rep"], r["p_con"], reason, nums)


# --- paired: the exact sign test of the median difference, against a SESOI ----------------


def sign_p(d: np.ndarray) -> np.ndarray:
    """One-sided exact sign-test p of P(d > 0) > 1/2 over the last axis: P(Bin(m, 1/2) >= k)
    with k the positive and m the non-zero values (ties dropped); 1 where every value is 0.
    Exact for every distribution whose median is 0, whatever its skew or tails."""
    d = np.asarray(d, float)
    k = np.sum(d > 0, axis=-1)
    m = k + np.sum(d < 0, axis=-1)
    return np.where(m > 0, stats.binom.sf(k - 1, np.maximum(m, 1), 0.5), 1.0)


def sign_test_codes(d: np.ndarray, sesoi: float = 0.0) -> dict[str, np.ndarray]:
    """The paired rule over the last axis of d (oriented: the claim says d > 0). Reproduced iff
    median(d) > 0 (exact sign test at 5 %); contradicted iff median(d) < sesoi (the same test
    on sesoi - d): an effect significantly below the smallest of interest, or reversed.
    Where both reject (0 < median < sesoi, a real but trivial effect) it is contradicted."""
    d = np.asarray(d, float)
    p_rep = sign_p(d)
    p_con = sign_p(sesoi - d)
    code = np.where(p_con < ALPHA, CON, np.where(p_rep < ALPHA, REP, INC))
    if d.shape[-1] < MIN_PAIRS:
        code = np.zeros_like(code)
    return {"code": code, "p_rep": p_rep, "p_con": p_con}


def shares(e: np.ndarray, sesoi: float) -> dict[str, float]:
    """What the two sign tests count: the share of untied values above 0 (pi_rep) and above
    the SESOI (pi_con); `--plan` and "needs N" compute power from them."""
    e = np.asarray(e, float)

    def above(t: float) -> float:
        m = int(np.sum(e != t))
        return float(np.sum(e > t) / m) if m else math.nan

    return {"pi_rep": above(0.0), "pi_con": above(sesoi)}


def oriented(d: np.ndarray, direction: str, margin: float = 0.0) -> np.ndarray:
    """The paired differences a - b turned so the claim reads `> 0`: less flips them,
    greater_equal (non-inferiority) adds the margin."""
    d = np.asarray(d, float)
    if direction == "less":
        return -d
    if direction == "greater_equal":
        return d + margin
    return d


def paired(a, b, direction: str = "greater", margin: float = 0.0, sesoi: float = 0.0) -> Decision:
    """A vs B on pairs sharing an init: the median of a - b (greater: > 0; less: < 0;
    greater_equal: > -margin), contradicted when it lies significantly below the claim's
    smallest effect of interest `sesoi` (for greater_equal: below -margin)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = a - b
    n = int(d.size)
    nums = describe_differences(d)
    nums.update({"iqm_a": iqm(a), "iqm_b": iqm(b), "margin": margin, "sesoi": sesoi})
    e = oriented(d, direction, margin)
    sesoi = 0.0 if direction == "greater_equal" else sesoi
    nums.update(shares(e, sesoi))
    if n < MIN_PAIRS:
        return Decision(INCONCLUSIVE, f"too few pairs (n = {n} < {MIN_PAIRS})", numbers=nums)
    r = sign_test_codes(e, sesoi)
    reason = "neither one-sided sign test p < 0.05"
    if int(r["code"]) == CON and r["p_rep"] < ALPHA:
        nums["trivial"] = True
    return _decide(int(r["code"]), r["p_rep"], r["p_con"], reason, nums)


def describe_differences(d: np.ndarray) -> dict:
    """Mean difference with its 95 % t-interval and d_z = mean / sd (shown, not tested), the
    median (tested) and P(a > b) with ties ½."""
    d = np.asarray(d, float)
    n = int(d.size)
    t = mean_t(d)
    sd = float(d.std(ddof=1)) if n > 1 else math.nan
    dz = t["mean"] / sd if n > 1 and sd > 0 else math.nan
    p_imp = float(np.mean((d > 0) + 0.5 * (d == 0))) if n else math.nan
    med = float(np.median(d)) if n else math.nan
    return {
        "n": n,
        "mean": t["mean"],
        "ci": t["ci"],
        "sd": sd,
        "d_z": dz,
        "p_improve": p_imp,
        "median": med,
    }


def trend(x, direction: str, sesoi: float = 0.0) -> Decision:
    """Per-run changes x (late minus early half): decreasing iff median(x) < 0 at 5 %, the exact
    sign test of the runs' changes (increasing mirrored); contradicted below `sesoi`."""
    x = np.asarray(x, float)
    n = int(x.size)
    nums = describe_differences(x)
    e = -x if direction == "decreasing" else x
    nums.update(shares(e, sesoi))
    if n < MIN_PAIRS:
        return Decision(INCONCLUSIVE, f"too few runs (n = {n} < {MIN_PAIRS})", numbers=nums)
    r = sign_test_codes(e, sesoi)
    return _decide(int(r["code"]), r["p_rep"], r["p_con"], "neither one-sided p < 0.05", nums)


# --- binary outcomes on pairs: exact McNemar -------------------------------------------------


def _cp_upper(k, n, a) -> np.ndarray:
    """One-sided Clopper-Pearson upper bound of k of n at confidence 1 - a (1 where k = n)."""
    k, n = np.asarray(k, float), np.asarray(n, float)
    return np.where(k >= n, 1.0, stats.beta.ppf(1 - a, k + 1, np.maximum(n - k, 1e-12)))


def _cp_lower(k, n, a) -> np.ndarray:
    """One-sided Clopper-Pearson lower bound of k of n at confidence 1 - a (0 where k = 0)."""
    k, n = np.asarray(k, float), np.asarray(n, float)
    return np.where(k <= 0, 0.0, stats.beta.ppf(a, np.maximum(k, 1e-12), n - k + 1))


def difference_upper(b, c, n, a) -> np.ndarray:
    """A (1 - a) upper bound on p10 - p01 = (2 pi - 1) P(discordant), pi = p10 / (p10 + p01):
    Clopper-Pearson bounds on pi (b of b + c) and on P(discordant) (b + c of n), each at
    1 - a/2 (Bonferroni): exact, a little conservative."""
    b, c = np.asarray(b, float), np.asarray(c, float)
    disc = b + c
    f = 2 * _cp_upper(b, disc, a / 2) - 1
    pd_hi, pd_lo = _cp_upper(disc, n, a / 2), _cp_lower(disc, n, a / 2)
    return np.where(f >= 0, f * pd_hi, f * pd_lo)


def _below_sesoi_p(b, c, n, sesoi: float) -> np.ndarray:
    """The smallest a at which the (1 - a) upper bound on p10 - p01 falls below `sesoi`
    (bisection; 1 where even a = 1 leaves it above)."""
    b = np.asarray(b, float)
    lo, hi = np.zeros_like(b), np.ones_like(b)
    ok = difference_upper(b, c, n, 1.0) < sesoi
    for _ in range(40):
        mid = (lo + hi) / 2
        below = difference_upper(b, c, n, mid) < sesoi
        lo, hi = np.where(below, lo, mid), np.where(below, mid, hi)
    return np.where(ok, hi, 1.0)


def mcnemar_codes(b: np.ndarray, c: np.ndarray, n=None, sesoi: float = 0.0) -> dict:
    """b pairs where only A shows the outcome, c where only B: reproduced iff A shows it more
    often (one-sided exact binomial on the b + c discordant pairs). Contradicted iff B does
    (sesoi 0), or, with a SESOI and the n pairs, iff the upper bound on the difference of the
    two shares, p10 - p01, is below it (`difference_upper`); contradiction wins where both."""
    b, c = np.asarray(b), np.asarray(c)
    disc = b + c
    p_rep = np.where(disc > 0, stats.binom.sf(b - 1, disc, 0.5), 1.0)
    if sesoi > 0:
        p_con = _below_sesoi_p(b, c, n, sesoi)
    else:
        p_con = np.where(disc > 0, stats.binom.cdf(b, disc, 0.5), 1.0)
    code = np.where(p_con < ALPHA, CON, np.where(p_rep < ALPHA, REP, INC))
    return {"code": code, "p_rep": p_rep, "p_con": p_con}


def mcnemar(x, y, sesoi: float = 0.0) -> Decision:
    """Outcome x (of A) more frequent than y (of B) on the same pairs: exact one-sided McNemar;
    contradicted when the difference of the shares is significantly below `sesoi`."""
    x, y = np.asarray(x, bool), np.asarray(y, bool)
    n = int(x.size)
    b, c = int(np.sum(x & ~y)), int(np.sum(~x & y))
    nums = {"n": n, "a_only": b, "b_only": c, "a_k": int(x.sum()), "b_k": int(y.sum())}
    nums["sesoi"] = sesoi
    if n < MIN_PAIRS:
        return Decision(INCONCLUSIVE, f"too few pairs (n = {n} < {MIN_PAIRS})", numbers=nums)
    r = mcnemar_codes(np.array(b), np.array(c), n, sesoi)
    nums["upper"] = float(difference_upper(b, c, n, ALPHA)) if sesoi > 0 else math.nan
    reason = f"{b + c} discordant pairs: one-sided exact p ≥ 0.05 (5 all one way would decide)"
    return _decide(int(r["code"]), r["p_rep"], r["p_con"], reason, nums)


# --- counts ---------------------------------------------------------------------------------


def wilson(k, n, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Wilson score interval of k of n at normal quantile z (vectorised)."""
    k, n = np.asarray(k, float), np.asarray(n, float)
    p = k / n
    den = 1 + z**2 / n
    mid = (p + z**2 / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / den
    return mid - half, mid + half


def newcombe(k1, n1, k2, n2, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Newcombe's hybrid score interval (his method 10) for p1 - p2, independent samples."""
    p1, p2 = np.asarray(k1, float) / n1, np.asarray(k2, float) / n2
    l1, u1 = wilson(k1, n1, z)
    l2, u2 = wilson(k2, n2, z)
    d = p1 - p2
    return d - np.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2), d + np.sqrt(
        (u1 - p1) ** 2 + (p2 - l2) ** 2
    )


def rate_codes(k, n: int, pk: int, pn: int, band: float = RATE_BAND) -> dict[str, np.ndarray]:
    """Ours k/n against the paper's pk/pn: reproduced iff the 90 % Newcombe interval of the
    difference lies inside ±band, contradicted iff the 95 % interval misses it. p_rep (the
    TOST p) and p_con are the levels at which the interval touches the band (bisection on z),
    so Holm can adjust them."""
    k = np.asarray(k, float)
    z90, z95 = stats.norm.ppf(0.95), stats.norm.ppf(0.975)
    lo90, hi90 = newcombe(k, n, pk, pn, z90)
    lo95, hi95 = newcombe(k, n, pk, pn, z95)
    d = k / n - pk / pn
    zl, zh = np.zeros_like(k), np.full_like(k, 12.0)
    for _ in range(50):  # the z at which the interval's near end reaches the band
        zm = (zl + zh) / 2
        lo, hi = newcombe(k, n, pk, pn, zm)
        misses = np.where(d > 0, lo > band, hi < -band)
        zl, zh = np.where(misses, zm, zl), np.where(misses, zh, zm)
    p_con = np.where(np.abs(d) > band, 2 * stats.norm.sf(zl), 1.0)
    zl, zh = np.zeros_like(k), np.full_like(k, 12.0)
    for _ in range(50):  # the z at which the interval's far end leaves the band
        zm = (zl + zh) / 2
        lo, hi = newcombe(k, n, pk, pn, zm)
        inside = (lo >= -band) & (hi <= band)
        zl, zh = np.where(inside, zm, zl), np.where(inside, zh, zm)
    # the TOST p: the (1 - 2p) interval just touches the band (0.5 where even z = 0 is outside)
    p_rep = np.where(np.abs(d) <= band, stats.norm.sf(zl), 1.0)
    code = np.where((lo90 >= -band) & (hi90 <= band), REP, np.where(p_con < ALPHA, CON, INC))
    code = np.where((lo95 > band) | (hi95 < -band), CON, code)
    return {
        "code": code,
        "p_rep": p_rep,
        "p_con": p_con,
        "ci90": (lo90, hi90),
        "ci95": (lo95, hi95),
    }


def rate(k: int, n: int, pk: int, pn: int, band: float = RATE_BAND) -> Decision:
    """A rate claim: k of our n runs against the paper's pk of pn (equivalence within ±band)."""
    if n < MIN_PAIRS:  # Wilson / Newcombe coverage is poor below 5; like the exact tests
        return Decision(
            INCONCLUSIVE, f"too few runs (n = {n} < {MIN_PAIRS})", numbers={"k": k, "n": n}
        )
    r = rate_codes(np.array(k), n, pk, pn, band)
    lo90, hi90 = (float(v) for v in r["ci90"])
    lo95, hi95 = (float(v) for v in r["ci95"])
    nums = {"k": k, "n": n, "p_hat": k / n, "diff": k / n - pk / pn, "ci90": (lo90, hi90)}
    nums["ci95"] = (lo95, hi95)
    reason = f"the 90 % interval of the difference is not inside ±{band}"
    if not math.isfinite(lo90):
        reason = "no interval"
    return _decide(int(r["code"]), r["p_rep"], r["p_con"], reason, nums)


def all_codes(e, n: int, bound: float = EXCEPTION_BOUND) -> dict[str, np.ndarray]:
    """e exceptions of n: reproduced iff P(X <= e | n, bound) < 5 % (the one-sided 95 % upper
    bound on the exception rate is below `bound`), contradicted iff P(X >= e) < 5 % (the lower
    bound is above it). Exact binomial; n >= 14 is needed with no exception at bound 0.2."""
    e = np.asarray(e)
    p_rep = stats.binom.cdf(e, n, bound)
    p_con = stats.binom.sf(e - 1, n, bound)
    code = np.where(p_rep < ALPHA, REP, np.where(p_con < ALPHA, CON, INC))
    return {"code": code, "p_rep": p_rep, "p_con": p_con}


ALL_BOUNDS = (0.2, 0.1, 0.05)
"""The exception bounds an `all` claim may carry, loosest first (EXCEPTION_BOUND the default)."""


def all_bound(paper_n: int) -> float:
    """An `all` claim's exception bound: the tightest of ALL_BOUNDS that the paper's own count
    (0 exceptions of paper_n) rules out at 5 % (P(0 of n | bound) < ALPHA); EXCEPTION_BOUND
    where it rules out none of them (its one example, or 10 of 10). The paper's 80 of 80 gives
    0.05 (0.95^80 = 0.017): a method failing one run in ten would have shown there."""
    ruled_out = [b for b in ALL_BOUNDS if (1 - b) ** paper_n < ALPHA]
    return min(ruled_out) if ruled_out else EXCEPTION_BOUND


def upper_bound(k: int, n: int, level: float = LEVEL) -> float:
    """One-sided Clopper-Pearson upper bound of k of n."""
    return 1.0 if k >= n else float(stats.beta.ppf(level, k + 1, n - k))


def lower_bound(k: int, n: int, level: float = LEVEL) -> float:
    """One-sided Clopper-Pearson lower bound of k of n."""
    return 0.0 if k <= 0 else float(stats.beta.ppf(1 - level, k, n - k + 1))


def all_or_none(e: int, n: int, bound: float = EXCEPTION_BOUND) -> Decision:
    """An "all" / "none" claim with e exceptions among n runs."""
    if n == 0:
        return Decision(INCONCLUSIVE, "no runs", numbers={"e": 0, "n": 0})
    r = all_codes(np.array(e), n, bound)
    nums = {"e": e, "n": n, "upper": upper_bound(e, n), "lower": lower_bound(e, n)}
    reason = (
        f"{e} exceptions of {n}: the 95 % upper bound on the exception rate, "
        f"{nums['upper']:.2f}, is not below {bound}"
    )
    return _decide(int(r["code"]), r["p_rep"], r["p_con"], reason, nums)


def typical_codes(k, n: int, share: float = TYPICAL_SHARE) -> dict[str, np.ndarray]:
    """k of n runs show the paper's example: reproduced iff the one-sided 95 % lower bound of
    the share is above `share` (exact binomial), contradicted iff the upper bound is below it."""
    k = np.asarray(k)
    p_rep = stats.binom.sf(k - 1, n, share)
    p_con = stats.binom.cdf(k, n, share)
    code = np.where(p_rep < ALPHA, REP, np.where(p_con < ALPHA, CON, INC))
    return {"code": code, "p_rep": p_rep, "p_con": p_con}


def typical(k: int, n: int, share: float = TYPICAL_SHARE) -> Decision:
    """The paper's one example as a claim on the share of runs that show it."""
    if n == 0:
        return Decision(INCONCLUSIVE, "no runs", numbers={"k": 0, "n": 0})
    r = typical_codes(np.array(k), n, share)
    nums = {"k": k, "n": n, "lower": lower_bound(k, n), "upper": upper_bound(k, n)}
    reason = (
        f"{k} of {n}: the share's 95 % bounds [{nums['lower']:.2f}, {nums['upper']:.2f}] "
        f"contain {share} (5 of 5 would decide)"
    )
    return _decide(int(r["code"]), r["p_rep"], r["p_con"], reason, nums)


# --- the thesis as a joint event over pairs -------------------------------------------------


def joint(events: np.ndarray, share: float) -> Decision:
    """Every event of a pair at once (events: (pairs, events) booleans, e.g. RG's loss lower and
    its policy worse): reproduced iff the share of pairs showing all of them is above `share`
    (one-sided exact binomial at 5 %), contradicted iff it is below."""
    ev = np.asarray(events, bool)
    ev = ev[:, None] if ev.ndim == 1 else ev
    n = int(ev.shape[0])
    both = np.all(ev, axis=1) if n else np.zeros(0, bool)
    k = int(both.sum())
    nums = {
        "n": n,
        "k": k,
        "each": [int(c) for c in ev.sum(axis=0)] if n else [],
        "share": share,
        "lower": lower_bound(k, n) if n else math.nan,
        "upper": upper_bound(k, n) if n else math.nan,
    }
    if n < MIN_PAIRS:
        return Decision(INCONCLUSIVE, f"too few pairs (n = {n} < {MIN_PAIRS})", numbers=nums)
    r = typical_codes(np.array(k), n, share)
    reason = (
        f"{k} of {n} pairs show every part: the share's one-sided 95 % bounds "
        f"[{nums['lower']:.2f}, {nums['upper']:.2f}] hold {share}"
    )
    return _decide(int(r["code"]), r["p_rep"], r["p_con"], reason, nums)


# --- at almost all noise scales ---------------------------------------------------------------

ALMOST = 0.8
""""At almost all the noise scales": a pair counts when A is above B at 4 in 5 of its alphas > 0
or more (the report's exception bound, 1 - EXCEPTION_BOUND, applied to the alphas)."""


def almost_all(xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
    """Per pair (rows: pairs, columns: alphas > 0): is A strictly above B at a share of at
    least ALMOST of the alphas where both are finite? NaN rows (no such alpha) are False."""
    xa, xb = np.asarray(xa, float), np.asarray(xb, float)
    ok = np.isfinite(xa) & np.isfinite(xb)
    above = np.sum((xa > xb) & ok, axis=-1)
    m = ok.sum(axis=-1)
    return (m > 0) & (above >= ALMOST * np.maximum(m, 1) - 1e-12)


# --- association: rank correlation within a group -------------------------------------------


def _ranks(x: np.ndarray) -> np.ndarray:
    """Average ranks over the last axis (ties share their mean rank)."""
    return stats.rankdata(x, axis=-1)


def _pearson_rows(rx: np.ndarray, ry: np.ndarray) -> np.ndarray:
    """Pearson correlation of rx with every row of ry (0 where either is constant)."""
    cx = rx - rx.mean()
    cy = ry - ry.mean(axis=-1, keepdims=True)
    den = np.sqrt(np.sum(cx**2) * np.sum(cy**2, axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, (cy @ cx) / np.where(den > 0, den, 1.0), 0.0)


def spearman_p(x, y, seed: int = SEED, draws: int = N_PERMUTATIONS) -> tuple[float, float, float]:
    """Spearman's rho of x and y and the one-sided permutation p-values of rho > 0 and of
    rho < 0 (y's ranks permuted, seeded; p = (1 + count) / (1 + draws); exact for
    independence whatever the ties)."""
    rx, ry = _ranks(np.asarray(x, float)), _ranks(np.asarray(y, float))
    rho = float(_pearson_rows(rx, ry[None, :])[0])
    rng = np.random.default_rng(seed)
    perm = rng.permuted(np.broadcast_to(ry, (draws, ry.size)), axis=1)
    null = _pearson_rows(rx, perm)
    eps = 1e-12
    p_pos = (1 + np.sum(null >= rho - eps)) / (1 + draws)
    p_neg = (1 + np.sum(null <= rho + eps)) / (1 + draws)
    return rho, float(p_pos), float(p_neg)


def fisher_interval(rho: float, n: int, level: float = LEVEL) -> tuple[float, float]:
    """Spearman's rho with a Fisher-z interval, Bonett & Wright's (2000) variance
    (1 + rho^2 / 2) / (n - 3); none below 4 runs."""
    if n < 4 or not math.isfinite(rho):
        return (math.nan, math.nan)
    r = min(max(rho, -0.999999), 0.999999)
    se = math.sqrt((1 + r**2 / 2) / (n - 3))
    z = stats.norm.ppf((1 + level) / 2)
    return (math.tanh(math.atanh(r) - z * se), math.tanh(math.atanh(r) + z * se))


def association(x, y, direction: str = "greater", seed: int = SEED) -> Decision:
    """Within one group: does x rank with y? greater: reproduced iff Spearman's rho > 0
    (one-sided permutation test at 5 %), contradicted iff rho < 0; less mirrored."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = int(x.size)
    if n < MIN_PAIRS:
        return Decision(
            INCONCLUSIVE, f"too few runs (n = {n} < {MIN_PAIRS})", numbers={"n": n, "rho": math.nan}
        )
    rho, p_pos, p_neg = spearman_p(x, y, seed)
    p_rep, p_con = (p_pos, p_neg) if direction == "greater" else (p_neg, p_pos)
    nums = {"n": n, "rho": rho, "ci": fisher_interval(rho, n)}
    code = CON if p_con < ALPHA else REP if p_rep < ALPHA else INC
    return _decide(code, p_rep, p_con, "neither one-sided permutation p < 0.05", nums)


# --- several tests at once ------------------------------------------------------------------


def conjunction(parts: list[Decision]) -> Decision:
    """ "A and B": reproduced iff every part is (intersection-union test: p = the largest part
    p, no correction needed); contradicted iff a part is contradicted (Bonferroni over parts)."""
    p_rep = max((p.p_reproduce for p in parts), default=math.nan)
    pc = [p.p_contradict for p in parts if math.isfinite(p.p_contradict)]
    p_con = min(1.0, len(parts) * min(pc)) if pc else math.nan
    if parts and all(p.verdict == REPRODUCED for p in parts):
        v = REPRODUCED
    elif math.isfinite(p_con) and p_con < ALPHA:
        v = CONTRADICTED
    else:
        v = INCONCLUSIVE
    return Decision(v, "not every part is reproduced" if v == INCONCLUSIVE else "", p_rep, p_con)


def holm(p) -> np.ndarray:
    """Holm's step-down adjusted p-values (NaN stays NaN and does not count in the family)."""
    p = np.asarray(p, float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = ok.size
    if m == 0:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    adj = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(adj)
    return out


# --- descriptive ----------------------------------------------------------------------------


def iqm(x) -> float:
    """Interquartile mean: the mean of the middle 50 % (rliable's IQM, trim_mean(x, 0.25))."""
    x = np.asarray(x, float)
    return float(stats.trim_mean(x, 0.25)) if x.size else math.nan


def mean_t(x, level: float = LEVEL) -> dict:
    """Mean with a Student-t interval (n = 1: no interval)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return {"n": 0, "mean": math.nan, "ci": (math.nan, math.nan)}
    m = float(x.mean())
    if n == 1:
        return {"n": 1, "mean": m, "ci": (math.nan, math.nan)}
    se = float(x.std(ddof=1) / math.sqrt(n))
    if se == 0:
        return {"n": n, "mean": m, "ci": (m, m)}
    lo, hi = stats.t.interval(level, n - 1, loc=m, scale=se)
    return {"n": n, "mean": m, "ci": (float(lo), float(hi))}


def clopper_pearson(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """Exact two-sided binomial interval for k successes of n."""
    if n == 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="exact")
    return (float(ci.low), float(ci.high))
