"""Statistics over runs and tasks for the figures, after rliable's definitions (numpy/scipy):
a seeded bootstrap band of the mean curve, per-env normalised returns, IQM with a stratified
bootstrap interval, and the probability of improvement. Pure functions over arrays; a score
matrix is (runs x tasks) with NaN where a task has fewer runs. docs/report.md, "Figures"."""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats

SEED = 20220101
"""Seed of every bootstrap here (the same as tdrg.report.stats.SEED)."""
LEVEL = 0.95
N_RESAMPLES = 2000
BLOCK = 1000
"""Points of a curve bootstrapped at once (bounds the memory: resamples x BLOCK floats)."""


def stratified_ci(
    samples: list[np.ndarray], statistic, seed: int = SEED, n_resamples: int = N_RESAMPLES
) -> tuple[float, float]:
    """95 % percentile bootstrap interval of `statistic(samples)`, each sample resampled with
    replacement apart from the others (`scipy.stats.bootstrap`, paired=False); a sample of one
    value stays as it is. `statistic` takes the list of samples, each with the resample axis
    first ((resamples, n) arrays), and returns one value per resample."""
    free = [i for i, v in enumerate(samples) if len(v) >= 2]
    if not free:
        return (math.nan, math.nan)

    def stat(*drawn, axis=-1):
        batch = drawn[0].shape[:-1]
        parts = [np.broadcast_to(np.asarray(v, float), (*batch, len(v))) for v in samples]
        for i, d in zip(free, drawn, strict=True):
            parts[i] = d
        return statistic(parts)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stats.DegenerateDataWarning)
        res = stats.bootstrap(
            tuple(np.asarray(samples[i], float) for i in free),
            stat,
            paired=False,
            vectorized=True,
            n_resamples=n_resamples,
            confidence_level=LEVEL,
            method="percentile",
            rng=np.random.default_rng(seed),
        )
    return (float(res.confidence_interval.low), float(res.confidence_interval.high))


# --- curves over training: mean of the runs with a bootstrap band ---------------------------


def mean_band(
    curves, seed: int = SEED, n_resamples: int = N_RESAMPLES
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over axis 0 of (runs, points) and a 95 % percentile bootstrap band of that mean,
    clipped to the data's range at each point; NaN-aware. Where fewer than 2 runs have a
    value the band is NaN (none is drawn). The resamples draw whole runs, the same draw at
    every point (a band of curves, as one would resample seeds); the resampled means are one
    matrix product, so a curve of thousands of points takes milliseconds."""
    c = np.asarray(curves, float)
    if c.ndim != 2:
        raise ValueError(f"curves must be (runs, points), got shape {c.shape}")
    npts = c.shape[1]
    ok = np.isfinite(c)
    n = ok.sum(axis=0)
    mean = np.full(npts, np.nan)
    lo, hi = np.full(npts, np.nan), np.full(npts, np.nan)
    if npts == 0:
        return mean, lo, hi
    has = n > 0
    mean[has] = np.nanmean(c[:, has], axis=0)
    # points with the same set of runs present are bootstrapped together
    patterns: dict[bytes, list[int]] = {}
    for j in np.flatnonzero(n >= 2):
        patterns.setdefault(ok[:, j].tobytes(), []).append(j)
    rng = np.random.default_rng(seed)
    q = [100 * (1 - LEVEL) / 2, 100 * (1 + LEVEL) / 2]
    for cols in patterns.values():
        cols = np.array(cols)
        sub = c[np.ix_(ok[:, cols[0]], cols)]  # (runs present, points)
        k = sub.shape[0]
        # a resample = how often each run is drawn; its mean = counts @ runs / k
        draws = rng.integers(0, k, size=(n_resamples, k))
        counts = (draws[:, :, None] == np.arange(k)).sum(axis=1) / k
        for s0 in range(0, len(cols), BLOCK):
            part = sub[:, s0 : s0 + BLOCK]
            lo[cols[s0 : s0 + BLOCK]], hi[cols[s0 : s0 + BLOCK]] = np.percentile(
                counts @ part, q, axis=0
            )
    dmin = np.where(has, np.nanmin(np.where(ok, c, np.inf), axis=0), np.nan)
    dmax = np.where(has, np.nanmax(np.where(ok, c, -np.inf), axis=0), np.nan)
    flat = n >= 2
    lo[flat] = np.clip(lo[flat], dmin[flat], dmax[flat])
    hi[flat] = np.clip(hi[flat], dmin[flat], dmax[flat])
    const = flat & (dmin == dmax)
    lo[const], hi[const] = dmin[const], dmax[const]
    return mean, lo, hi


# --- scores over tasks -------------------------------------------------------------------------


def return_range(
    step_reward: float, terminal_rewards: list[float], horizon: int
) -> tuple[float, float]:
    """The lowest and highest undiscounted return an episode of at most `horizon` steps can
    have: every step pays `step_reward`, except a terminating one, which pays one of
    `terminal_rewards` and ends it; an episode that never terminates runs `horizon` steps."""
    if horizon < 1:
        raise ValueError(f"horizon must be at least 1, got {horizon}")
    ends = [horizon * step_reward]
    for r_t in terminal_rewards:  # terminate at step k = 1 .. horizon: (k - 1) steps, then r_t
        ends += [r_t, (horizon - 1) * step_reward + r_t]
    return (float(min(ends)), float(max(ends)))


def normalise(x, low: float, high: float) -> np.ndarray:
    """(x - low) / (high - low): 0 at the env's worst possible return, 1 at its best."""
    if not high > low:
        raise ValueError(f"normalisation needs high > low, got [{low}, {high}]")
    return (np.asarray(x, float) - low) / (high - low)


def score_matrix(per_task: list) -> np.ndarray:
    """(runs x tasks) from one 1-D array of run scores per task, NaN-padded."""
    cols = [np.asarray(v, float).ravel() for v in per_task]
    out = np.full((max([len(v) for v in cols] + [0]), len(cols)), np.nan)
    for j, v in enumerate(cols):
        out[: len(v), j] = v
    return out


def _columns(scores) -> list[np.ndarray]:
    s = np.asarray(scores, float)
    if s.ndim != 2:
        raise ValueError(f"scores must be (runs, tasks), got shape {s.shape}")
    return [s[np.isfinite(s[:, j]), j] for j in range(s.shape[1])]


def iqm(scores) -> float:
    """Interquartile mean over every run of every task: scipy's trim_mean(…, 0.25) of the pooled
    finite scores (rliable's IQM)."""
    x = np.asarray(scores, float).ravel()
    x = x[np.isfinite(x)]
    return float(stats.trim_mean(x, 0.25)) if x.size else math.nan


def iqm_ci(
    scores, seed: int = SEED, n_resamples: int = N_RESAMPLES
) -> tuple[float, tuple[float, float]]:
    """IQM and its 95 % stratified percentile bootstrap interval: each task's runs are resampled
    with replacement within that task (rliable's StratifiedBootstrap); a task with one run stays
    fixed. Fewer than 2 runs in all: no interval."""
    cols = [c for c in _columns(scores) if c.size]
    if not cols:
        return math.nan, (math.nan, math.nan)
    est = iqm(np.concatenate(cols))
    if np.ptp(np.concatenate(cols)) == 0:
        return est, (est, est) if any(c.size >= 2 for c in cols) else (math.nan, math.nan)
    ci = stratified_ci(
        cols,
        lambda parts: stats.trim_mean(np.concatenate(parts, axis=-1), 0.25, axis=-1),
        seed,
        n_resamples,
    )
    return est, ci


def _p_greater(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + ½ P(X = Y) over all pairs of the last axes (Mann-Whitney U / (n m))."""
    d = x[..., :, None] - y[..., None, :]
    return np.mean((d > 0) + 0.5 * (d == 0), axis=(-2, -1))


def prob_improvement(x, y) -> float:
    """rliable's probability of improvement of X over Y: the mean over tasks of
    P(X > Y) + ½ P(X = Y), each from all pairs of X's and Y's runs of that task. Tasks where
    either method has no run are left out."""
    cx, cy = _columns(x), _columns(y)
    if len(cx) != len(cy):
        raise ValueError(f"x has {len(cx)} tasks, y has {len(cy)}")
    per = [float(_p_greater(a, b)) for a, b in zip(cx, cy, strict=True) if a.size and b.size]
    return float(np.mean(per)) if per else math.nan


def prob_improvement_ci(
    x, y, seed: int = SEED, n_resamples: int = N_RESAMPLES
) -> tuple[float, tuple[float, float]]:
    """The probability of improvement and its 95 % percentile bootstrap interval: X's and Y's
    runs resampled independently within each task (rliable's StratifiedIndependentBootstrap).
    No interval when no task has at least 2 runs of each method."""
    cx, cy = _columns(x), _columns(y)
    if len(cx) != len(cy):
        raise ValueError(f"x has {len(cx)} tasks, y has {len(cy)}")
    pairs = [(a, b) for a, b in zip(cx, cy, strict=True) if a.size and b.size]
    est = float(np.mean([_p_greater(a, b) for a, b in pairs])) if pairs else math.nan
    if not pairs or all(a.size < 2 and b.size < 2 for a, b in pairs):
        return est, (math.nan, math.nan)
    if all(a.min() > b.max() or b.min() > a.max() for a, b in pairs) or all(
        np.ptp(np.concatenate([a, b])) == 0 for a, b in pairs
    ):
        return est, (est, est)  # every resample gives the same value
    k = len(pairs)
    ci = stratified_ci(
        [a for a, _ in pairs] + [b for _, b in pairs],
        lambda p: np.mean([_p_greater(p[i], p[k + i]) for i in range(k)], axis=0),
        seed,
        n_resamples,
    )
    return est, ci
