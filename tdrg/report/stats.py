"""The report's statistics (scipy.stats only; docs/report.md says what each one means).

Every function returns a plain dict: the estimate, its interval, n, p where there is a test,
and the bootstrap seed where one is drawn, so every printed number carries all of them.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

SEED = 20220101
"""Seed of every bootstrap (printed beside each bootstrap interval)."""
LEVEL = 0.95
N_RESAMPLES = 2000


def iqm(x) -> float:
    """Interquartile mean: the mean of the middle 50 % (rliable's IQM, trim_mean(x, 0.25))."""
    x = np.asarray(x, float)
    return float(stats.trim_mean(x, 0.25)) if x.size else math.nan


def clopper_pearson(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """Exact binomial interval for k successes of n."""
    if n == 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="exact")
    return (float(ci.low), float(ci.high))


def count(k: int, n: int) -> dict:
    lo, hi = clopper_pearson(k, n)
    return {"k": int(k), "n": int(n), "p_hat": k / n if n else math.nan, "ci": (lo, hi)}


def fisher(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided Fisher's exact p for k1/n1 against k2/n2."""
    return float(stats.fisher_exact([[k1, n1 - k1], [k2, n2 - k2]]).pvalue)


def mcnemar_exact(a, b) -> dict:
    """Exact McNemar on paired 0/1 outcomes: a two-sided binomial test on the discordant pairs."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    n10, n01 = int(np.sum(a & ~b)), int(np.sum(~a & b))
    d = n10 + n01
    p = float(stats.binomtest(n10, d, 0.5).pvalue) if d else 1.0
    return {"a_only": n10, "b_only": n01, "discordant": d, "n": int(a.size), "p": p}


def _boot_ci(data, statistic, paired: bool, seed: int) -> tuple[float, float]:
    n = len(data[0])
    if n < 2:
        return (math.nan, math.nan)
    if np.ptp(np.concatenate([np.ravel(d) for d in data])) == 0 or (
        paired and np.ptp(np.asarray(data[0]) - np.asarray(data[1])) == 0
    ):
        v = float(statistic(*data))
        return (v, v)  # every resample gives the same value
    res = stats.bootstrap(
        data,
        statistic,
        paired=paired,
        vectorized=False,
        n_resamples=N_RESAMPLES,
        confidence_level=LEVEL,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    return (float(res.confidence_interval.low), float(res.confidence_interval.high))


def paired(a, b, seed: int = SEED) -> dict:
    """A minus B paired by seed: mean difference with a bootstrap CI, Wilcoxon, P(A > B).

    Wilcoxon signed-rank uses zero_method="zsplit" (zero differences, common in Grid World where
    both methods reach the goal, split their ranks between the two signs) and is exact or normal
    as scipy picks; P(A > B) counts ties as 1/2 (rliable's probability of improvement) and its CI
    is a paired percentile bootstrap.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    n = int(a.size)
    d = a - b
    out = {"n": n, "seed": seed, "iqm_a": iqm(a), "iqm_b": iqm(b)}
    if n == 0:
        return {
            **out,
            "mean": math.nan,
            "ci": (math.nan, math.nan),
            "p": math.nan,
            "p_improve": math.nan,
            "p_improve_ci": (math.nan, math.nan),
        }
    out["mean"] = float(d.mean())
    out["ci"] = _boot_ci((a, b), lambda x, y: np.mean(x - y), True, seed)
    if n >= 2 and np.any(d != 0):
        out["p"] = float(stats.wilcoxon(a, b, zero_method="zsplit").pvalue)
    else:
        out["p"] = 1.0 if n >= 2 else math.nan
    pi = lambda x, y: np.mean((x > y) + 0.5 * (x == y))
    out["p_improve"] = float(pi(a, b))
    out["p_improve_ci"] = _boot_ci((a, b), pi, True, seed)
    return out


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


def band(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95 % t-band over axis 0 of (trials, points); NaN-aware."""
    c = np.asarray(curves, float)
    m = np.nanmean(c, axis=0)
    n = np.sum(np.isfinite(c), axis=0)
    sd = np.nanstd(c, axis=0, ddof=1) if c.shape[0] > 1 else np.zeros_like(m)
    half = np.where(
        n > 1, stats.t.ppf(0.975, np.maximum(n - 1, 1)) * sd / np.sqrt(np.maximum(n, 1)), 0
    )
    return m, m - half, m + half
