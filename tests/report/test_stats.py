"""The report's statistics against hand-computed values (fast)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdrg.report import stats


def test_clopper_pearson_and_one_sided_bounds_hand_values():
    lo, hi = stats.clopper_pearson(38, 80)
    assert (round(lo, 3), round(hi, 3)) == (0.362, 0.590)
    assert stats.upper_bound(0, 14) == pytest.approx(1 - 0.05 ** (1 / 14))  # 0.1926
    assert stats.lower_bound(5, 5) == pytest.approx(0.05 ** (1 / 5))  # 0.5493


def test_iqm_is_the_mean_of_the_middle_half():
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)  # mean of 3,4,5,6


def test_paired_every_pair_plus_two():
    a = np.array([3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
    d = stats.paired(a, a - 2.0, "greater")
    assert d.verdict == stats.REPRODUCED and d.p_reproduce == 1 / 256  # one flip of 256
    assert d.numbers["mean"] == 2 and d.numbers["ci"] == (2, 2) and d.numbers["p_improve"] == 1
    assert stats.paired(a, a - 2.0, "less").verdict == stats.CONTRADICTED


def test_paired_ties_only_is_inconclusive_and_non_inferiority_uses_the_margin():
    same = stats.paired([1.0] * 6, [1.0] * 6, "greater")
    assert same.verdict == stats.INCONCLUSIVE and same.numbers["p_improve"] == 0.5
    ni = stats.paired([1.0] * 6, [1.0] * 6, "greater_equal", margin=0.1)
    assert ni.verdict == stats.REPRODUCED  # all ties are within any positive margin
    worse = stats.paired([0.0] * 6, [1.0] * 6, "greater_equal", margin=0.1)
    assert worse.verdict == stats.CONTRADICTED


def test_equivalence_hand_value():
    x = [1.0, 2.0, 3.0]  # mean 2, se 1/sqrt(3); t_{0.95,2} = 2.919986
    d = stats.equivalence(x, 2.0, 2.0)
    half = 2.919986 / math.sqrt(3)
    assert d.numbers["ci90"] == pytest.approx((2 - half, 2 + half), abs=1e-5)
    assert d.verdict == stats.REPRODUCED  # [0.31, 3.69] inside [0, 4]
    assert stats.equivalence(x, 2.0, 1.0).verdict == stats.INCONCLUSIVE
    assert stats.equivalence(x, 20.0, 1.0).verdict == stats.CONTRADICTED


def test_mcnemar_one_sided_on_discordant_pairs():
    d = stats.mcnemar([1] * 6 + [0] * 4, [0] * 10)
    assert d.numbers["a_only"] == 6 and d.p_reproduce == pytest.approx(0.5**6)
    assert d.verdict == stats.REPRODUCED
    assert stats.mcnemar([1] * 4, [0] * 4).verdict == stats.INCONCLUSIVE  # too few pairs


def test_rate_all_typical_thresholds():
    assert stats.rate(38, 80, 38, 80).verdict == stats.REPRODUCED
    assert stats.rate(4, 8, 38, 80).verdict == stats.INCONCLUSIVE
    assert stats.rate(80, 80, 3, 20).verdict == stats.CONTRADICTED
    assert stats.rate(2, 2, 3, 20).verdict == stats.INCONCLUSIVE  # below 5 runs
    assert stats.all_or_none(0, 8).verdict == stats.INCONCLUSIVE  # upper bound 0.31
    assert stats.all_or_none(8, 10).verdict == stats.CONTRADICTED
    assert stats.typical(4, 4).verdict == stats.INCONCLUSIVE
