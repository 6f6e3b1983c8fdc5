"""The report's statistics against hand-computed values (fast)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdrg.report import stats


def test_clopper_pearson_hand_values():
    lo, hi = stats.clopper_pearson(38, 80)
    assert (round(lo, 3), round(hi, 3)) == (0.362, 0.590)
    lo, hi = stats.clopper_pearson(0, 80)
    assert lo == 0 and round(hi, 3) == 0.045
    lo, hi = stats.clopper_pearson(80, 80)
    assert hi == 1 and round(lo, 3) == 0.955


def test_iqm_is_the_mean_of_the_middle_half():
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)  # mean of 3,4,5,6


def test_paired_difference_ci_and_wilcoxon():
    a = np.array([3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])
    b = a - 2.0  # every pair differs by exactly +2
    p = stats.paired(a, b)
    assert p["mean"] == 2 and p["ci"] == (2, 2) and p["p_improve"] == 1
    assert p["n"] == 8 and p["seed"] == stats.SEED
    assert p["p"] == pytest.approx(2 / 2**8)  # exact two-sided signed-rank, all signs +


def test_paired_ties_are_split_not_dropped():
    a = np.array([1.0, 1, 1, 1, 2, 3])
    b = np.array([1.0, 1, 1, 1, 1, 1])
    p = stats.paired(a, b)
    assert p["p_improve"] == pytest.approx((2 + 0.5 * 4) / 6)  # ties count 1/2
    assert 0 < p["p"] <= 1
    again = stats.paired(a, b)
    assert again["ci"] == p["ci"]  # seeded bootstrap: the same interval twice
    assert p["ci"][0] >= 0


def test_all_ties_give_no_effect():
    p = stats.paired([1.0, 1, 1], [1.0, 1, 1])
    assert p["mean"] == 0 and p["ci"] == (0, 0) and p["p"] == 1 and p["p_improve"] == 0.5


def test_mean_t_interval_hand_value():
    t = stats.mean_t([1.0, 2.0, 3.0])
    # mean 2, sd 1, se 1/sqrt(3), t_{0.975,2} = 4.302653
    half = 4.302653 / math.sqrt(3)
    assert t["mean"] == 2 and t["ci"] == pytest.approx((2 - half, 2 + half), abs=1e-5)
    assert math.isnan(stats.mean_t([5.0])["ci"][0])


def test_mcnemar_exact_on_discordant_pairs():
    a = [1] * 6 + [0] * 4
    b = [0] * 6 + [0] * 4  # 6 discordant, all one way: p = 2 * 0.5**6
    m = stats.mcnemar_exact(a, b)
    assert m["discordant"] == 6 and m["p"] == pytest.approx(2 * 0.5**6)


def test_fisher_exact_hand_value():
    # 2/2 vs 0/80: p = 1 / C(82, 2) = 1/3321
    assert stats.fisher(2, 2, 0, 80) == pytest.approx(1 / 3321)
