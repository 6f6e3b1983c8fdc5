"""Each decision rule on runs drawn from a known truth (fixed seed, many replicates).

Per kind: the share of wrong verdicts is at most 5 % plus Monte Carlo error at n = 5, 10, 20
(count kinds: computed exactly from the binomial, no Monte Carlo error), and as n grows under
one truth the verdict converges to the right one and never turns from reproduced into
contradicted. Vectorised: the whole file runs in a few seconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from tdrg.report import stats
from tdrg.report.stats import CON, INC, REP

R = 2000
"""Replicates per Monte Carlo check."""
MC = 3 * math.sqrt(0.05 * 0.95 / R)
"""Three Monte Carlo standard errors of a 5 % rate over R replicates."""
SMALL_N = (5, 10, 20)


def rng(tag: int) -> np.random.Generator:
    return np.random.default_rng(1000 + tag)


def flip_share(codes: np.ndarray) -> float:
    """Share of replicates (axis 1) reproduced at some n and contradicted at a larger n."""
    seen = np.logical_or.accumulate(codes == REP, axis=0)
    return float(np.mean(np.any(seen[:-1] & (codes[1:] == CON), axis=0)))


def share(codes: np.ndarray, code: int) -> float:
    return float(np.mean(codes == code))


# --- value: TOST ----------------------------------------------------------------------------

X, TOL, SD = -0.2, 0.02, 0.02


def value_codes(mu: float, n: int, g: np.random.Generator) -> np.ndarray:
    return stats.equivalence_codes(g.normal(mu, SD, size=(R, n)), X, TOL)["code"]


@pytest.mark.parametrize("n", SMALL_N)
def test_value_error_rates_at_small_n(n):
    g = rng(n)
    assert share(value_codes(X, n, g), CON) <= 0.05 + MC  # truth = the paper's value
    assert share(value_codes(X + TOL, n, g), REP) <= 0.05 + MC  # truth on the band's edge
    assert share(value_codes(X - TOL, n, g), REP) <= 0.05 + MC
    assert share(value_codes(X + 3 * TOL, n, g), REP) <= 0.05 + MC  # clearly off


def test_value_below_three_runs_is_always_inconclusive():
    g = rng(2)
    for n in (1, 2):
        x = g.normal(X, SD / 100, size=(R, n))
        assert np.all(stats.equivalence_codes(x, X, TOL)["code"] == INC)
    assert stats.equivalence([X, X], X, TOL).verdict == stats.INCONCLUSIVE


def test_value_converges_and_never_flips():
    g = rng(3)
    ns = (3, 5, 10, 20, 50, 100)
    for mu, right, wrong in ((X, REP, CON), (X + 2.5 * TOL, CON, REP)):
        x = g.normal(mu, SD, size=(R, ns[-1]))  # one sequence per replicate: nested prefixes
        codes = np.stack([stats.equivalence_codes(x[:, :n], X, TOL)["code"] for n in ns])
        rights = [share(c, right) for c in codes]
        assert all(share(c, wrong) <= 0.05 + MC for c in codes)
        assert rights[-1] >= 0.95 and rights[-1] >= rights[0] + 0.3, rights
        assert flip_share(codes) <= 0.01  # reproduced, then contradicted by more data


# --- paired and trend: the exact sign test of the median ------------------------------------


def flip_codes(d: np.ndarray) -> np.ndarray:
    """The paired rule with no SESOI (contradicted only by a reversed median)."""
    return stats.sign_test_codes(d)["code"]


def test_sign_test_is_exact_on_hand_cases():
    assert stats.sign_p(np.ones(5)) == 1 / 32
    assert stats.sign_p(np.array([3.0, 2, 1, -0.5, 4])) == pytest.approx(6 / 32)  # k >= 4 of 5
    assert stats.sign_p(np.zeros(6)) == 1.0  # every pair tied: no untied pair
    assert stats.sign_p(np.array([1.0, 1, 1, 1, 1, 0, 0])) == 1 / 32  # ties dropped
    assert stats.sign_p(np.ones(20)) == 0.5**20  # exact at any n, no Monte Carlo


@pytest.mark.parametrize("n", SMALL_N)
def test_paired_error_rates_at_small_n(n):
    g = rng(10 + n)
    null = flip_codes(g.normal(0, 1, size=(R, n)))
    assert share(null, REP) <= 0.05 + MC and share(null, CON) <= 0.05 + MC
    ties = g.normal(0, 1, size=(R, n)) * (g.random((R, n)) < 0.4)  # most pairs tie (Grid World)
    assert share(flip_codes(ties), REP) <= 0.05 + MC
    effect = flip_codes(g.normal(1, 1, size=(R, n)))
    assert share(effect, CON) <= 0.05 + MC
    margin = 0.5  # non-inferiority: truth exactly at -margin must not reproduce
    ni = flip_codes(g.normal(-margin, 1, size=(R, n)) + margin)
    assert share(ni, REP) <= 0.05 + MC


def test_paired_below_five_pairs_is_too_few():
    d = stats.paired([5.0, 6, 7, 8], [0.0, 0, 0, 0])
    assert d.verdict == stats.INCONCLUSIVE and "too few pairs" in d.reason
    assert stats.paired([5.0, 6, 7, 8, 9], [0.0] * 5).verdict == stats.REPRODUCED


def test_paired_converges_and_never_flips():
    g = rng(20)
    ns = (5, 10, 20, 30, 50)
    for delta, right, wrong in ((0.7, REP, CON), (-0.7, CON, REP)):
        d = g.normal(delta, 1, size=(R // 2, ns[-1]))
        codes = np.stack([flip_codes(d[:, :n]) for n in ns])
        rights = [share(c, right) for c in codes]
        assert all(share(c, wrong) <= 0.05 + MC for c in codes)
        assert rights[-1] >= 0.9 and rights[-1] >= rights[0] + 0.5, rights
        assert flip_share(codes) <= 0.01  # reproduced, then contradicted by more data


def test_trend_is_the_sign_flip_on_the_runs_changes():
    assert stats.trend([-1.0, -2, -0.5, -3, -1], "decreasing").verdict == stats.REPRODUCED
    assert stats.trend([-1.0, -2, -0.5, -3, -1], "increasing").verdict == stats.CONTRADICTED
    assert stats.trend([-1.0, -2, -0.5, -3], "decreasing").verdict == stats.INCONCLUSIVE


# --- binary outcomes on pairs: McNemar ------------------------------------------------------


def mcnemar_codes(px: float, py: float, n: int, g) -> np.ndarray:
    x, y = g.random((R, n)) < px, g.random((R, n)) < py
    return stats.mcnemar_codes(np.sum(x & ~y, axis=1), np.sum(~x & y, axis=1))["code"]


@pytest.mark.parametrize("n", SMALL_N)
def test_mcnemar_error_rates_at_small_n(n):
    g = rng(30 + n)
    null = mcnemar_codes(0.4, 0.4, n, g)
    assert share(null, REP) <= 0.05 + MC and share(null, CON) <= 0.05 + MC
    assert share(mcnemar_codes(0.475, 0.0, n, g), CON) <= 0.05 + MC


def test_mcnemar_converges():
    g = rng(40)
    rights = [share(mcnemar_codes(0.475, 0.0, n, g), REP) for n in (5, 10, 20, 40)]
    assert rights == sorted(rights) and rights[-1] >= 0.95, rights


# --- counts: exact probabilities over the binomial ------------------------------------------


def p_code(codes_of, n: int, p: float, code: int) -> float:
    """Exact P(verdict == code) when k ~ Binomial(n, p)."""
    k = np.arange(n + 1)
    return float(np.sum(sps.binom.pmf(k, n, p) * (codes_of(k, n) == code)))


def rate(pk, pn):
    return lambda k, n: stats.rate_codes(k, n, pk, pn)["code"]


@pytest.mark.parametrize("n", SMALL_N)
@pytest.mark.parametrize("pk, pn", [(38, 80), (3, 20), (9, 10)])
def test_rate_error_rates_at_small_n(n, pk, pn):
    p0 = pk / pn
    assert p_code(rate(pk, pn), n, p0, CON) <= 0.05  # truth = the paper's rate
    far = p0 + 0.4 if p0 < 0.5 else p0 - 0.4
    assert p_code(rate(pk, pn), n, far, REP) <= 0.05
    edge = p0 + 0.15 if p0 < 0.5 else p0 - 0.15
    assert p_code(rate(pk, pn), n, edge, REP) <= 0.05


def test_rate_converges():
    ns = (20, 100, 400, 1500)
    rights = [p_code(rate(38, 80), n, 0.475, REP) for n in ns]
    assert rights == sorted(rights) and rights[-1] >= 0.8, rights
    wrongs = [p_code(rate(38, 80), n, 0.475, CON) for n in ns]
    assert max(wrongs) <= 0.05
    far = [p_code(rate(38, 80), n, 0.9, CON) for n in ns]
    assert far == sorted(far) and far[-1] >= 0.99


def test_newcombe_hand_value():
    # Newcombe (1998), Table II example (56/70 vs 48/80): 95 % hybrid score 0.0524 to 0.3339
    lo, hi = stats.newcombe(56, 70, 48, 80, sps.norm.ppf(0.975))
    assert (round(float(lo), 4), round(float(hi), 4)) == (0.0524, 0.3339)


def all_codes(k, n):
    return stats.all_codes(k, n)["code"]


@pytest.mark.parametrize("n", (*SMALL_N, 14, 40))
def test_all_or_none_error_rates(n):
    assert p_code(all_codes, n, 0.2, REP) <= 0.05  # exceptions exactly at the bound
    assert p_code(all_codes, n, 0.2, CON) <= 0.05
    assert p_code(all_codes, n, 0.0, CON) == 0.0
    assert p_code(all_codes, n, 0.5, REP) <= 0.05


def test_all_or_none_needs_fourteen_runs_and_converges():
    assert stats.all_or_none(0, 13).verdict == stats.INCONCLUSIVE
    assert stats.all_or_none(0, 14).verdict == stats.REPRODUCED
    ns = (14, 40, 100, 300)
    good = [p_code(all_codes, n, 0.05, REP) for n in ns]
    bad = [p_code(all_codes, n, 0.5, CON) for n in ns]
    assert good[-1] >= 0.99 and bad[-1] >= 0.99 and good[1] < good[-1], (good, bad)


def typical_codes(k, n):
    return stats.typical_codes(k, n)["code"]


@pytest.mark.parametrize("n", SMALL_N)
def test_typical_error_rates(n):
    assert p_code(typical_codes, n, 0.5, REP) <= 0.05
    assert p_code(typical_codes, n, 0.5, CON) <= 0.05
    assert p_code(typical_codes, n, 0.9, CON) <= 0.05
    assert p_code(typical_codes, n, 0.1, REP) <= 0.05


def test_typical_converges_and_decides_from_five():
    assert stats.typical(4, 4).verdict == stats.INCONCLUSIVE
    assert stats.typical(5, 5).verdict == stats.REPRODUCED
    assert stats.typical(0, 5).verdict == stats.CONTRADICTED
    ns = (5, 10, 20, 40, 80)
    up = [p_code(typical_codes, n, 0.8, REP) for n in ns]
    down = [p_code(typical_codes, n, 0.2, CON) for n in ns]
    assert up[-1] >= 0.99 and down[-1] >= 0.99 and up[0] < up[-1]


# --- several at once ------------------------------------------------------------------------


def test_holm_controls_the_familywise_rate_and_matches_hand_values():
    adj = stats.holm([0.01, 0.04, 0.03, math.nan])
    assert np.allclose(adj[:3], [0.03, 0.06, 0.06]) and math.isnan(adj[3])
    p = rng(50).random((R, 10))  # ten true nulls
    any_false = np.mean([np.any(stats.holm(row) < 0.05) for row in p])
    assert any_false <= 0.05 + MC


def test_conjunction_reproduces_only_when_every_part_does():
    rep = stats.Decision(stats.REPRODUCED, p_reproduce=0.01, p_contradict=1.0)
    inc = stats.Decision(stats.INCONCLUSIVE, p_reproduce=0.3, p_contradict=0.5)
    con = stats.Decision(stats.CONTRADICTED, p_reproduce=1.0, p_contradict=0.001)
    assert stats.conjunction([rep, rep]).verdict == stats.REPRODUCED
    assert stats.conjunction([rep, inc]).verdict == stats.INCONCLUSIVE
    assert stats.conjunction([rep, con]).verdict == stats.CONTRADICTED
    g = rng(60)  # both parts at the null: P(both reproduced) <= 5 %
    a = stats.sign_test_codes(g.normal(0, 1, (R, 10)))["code"]
    b = stats.sign_test_codes(g.normal(0.5, 1, (R, 10)))["code"]
    assert share(np.where((a == REP) & (b == REP), REP, INC), REP) <= 0.05 + MC
