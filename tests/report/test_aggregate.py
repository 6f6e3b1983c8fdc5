"""tdrg.report.aggregate: hand-computed arrays and simulations with a known truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from tdrg.report import aggregate as A

# --- the band of the mean over training --------------------------------------------------------


def test_band_at_n2_stays_inside_the_two_runs_where_a_t_band_does_not():
    # a bimodal bounded reward: one run stuck at -1, one at the optimum 0.95
    c = np.array([[-1.0, -1.0, 0.95], [0.95, -1.0, -1.0]])
    mean, lo, hi = A.mean_band(c)
    assert np.allclose(mean, [-0.025, -1.0, -0.025])
    assert np.all(lo >= c.min(axis=0)) and np.all(hi <= c.max(axis=0))
    # at n = 2 the resampled means are {a, (a+b)/2, b}: the 95 % band is exactly [a, b]
    assert np.allclose(lo, [-1.0, -1.0, -1.0]) and np.allclose(hi, [0.95, -1.0, 0.95])
    half_t = stats.t.ppf(0.975, 1) * c.std(axis=0, ddof=1) / math.sqrt(2)
    assert (mean - half_t)[0] < -12 / 2  # the old t-band went far outside the data


def test_band_never_leaves_the_data_range_and_covers_the_mean():
    rng = np.random.default_rng(3)
    for n in (2, 3, 5, 12):
        c = rng.choice([0.0, 1.0], size=(n, 30), p=[0.7, 0.3]) * rng.uniform(0.5, 1, (n, 30))
        mean, lo, hi = A.mean_band(c)
        assert np.all(lo >= c.min(axis=0) - 1e-12), n
        assert np.all(hi <= c.max(axis=0) + 1e-12), n
        assert np.all(lo <= mean + 1e-12) and np.all(mean <= hi + 1e-12), n


def test_band_is_seeded_and_handles_one_run_nan_and_constant_points():
    c = np.array([[1.0, 2.0, np.nan, 5.0], [3.0, 2.0, np.nan, np.nan], [2.0, 2.0, 4.0, 9.0]])
    m1, lo1, hi1 = A.mean_band(c)
    m2, lo2, hi2 = A.mean_band(c)
    assert np.array_equal(lo1, lo2, equal_nan=True) and np.array_equal(hi1, hi2, equal_nan=True)
    assert np.allclose(m1, [2.0, 2.0, 4.0, 7.0])
    assert (lo1[1], hi1[1]) == (2.0, 2.0)  # every run at 2: no width
    assert np.isnan(lo1[2]) and np.isnan(hi1[2])  # one run there: no band
    assert 5.0 <= lo1[3] <= hi1[3] <= 9.0
    m, lo, hi = A.mean_band(np.array([[1.0, 2.0]]))
    assert np.allclose(m, [1, 2]) and np.all(np.isnan(lo)) and np.all(np.isnan(hi))


def test_band_equals_scipys_percentile_bootstrap_of_the_mean():
    """The resample-counts shortcut is the percentile bootstrap of the mean, up to Monte Carlo
    error (scipy.stats.bootstrap with its own draws)."""
    rng = np.random.default_rng(2)
    c = rng.exponential(size=(8, 5))
    _, lo, hi = A.mean_band(c, n_resamples=20000)
    for j in range(5):
        ci = stats.bootstrap(
            (c[:, j],),
            np.mean,
            n_resamples=20000,
            method="percentile",
            rng=np.random.default_rng(j),
        ).confidence_interval
        assert lo[j] == pytest.approx(ci.low, abs=0.03) and hi[j] == pytest.approx(
            ci.high, abs=0.03
        )


def test_band_covers_the_true_mean_near_nominal():
    """Normal runs, known mean 0: the per-point band contains 0 in about 95 % of points (n=20:
    the percentile bootstrap is a little narrow, so the bar is 0.90)."""
    rng = np.random.default_rng(11)
    c = rng.normal(size=(20, 600))
    _, lo, hi = A.mean_band(c)
    cover = np.mean((lo <= 0) & (hi >= 0))
    assert 0.90 <= cover <= 0.985, cover


# --- normalisation -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "step, ends, horizon, want",
    [
        (-0.01, [1.0, -1.0], 100, (-1.99, 1.0)),  # Grid World: 99 steps then a trap; a goal at once
        (1.0, [-5.0], 500, (-5.0, 500.0)),  # Cart Pole: fall at once; survive the horizon
        (-1.0, [1.0], 1000, (-1000.0, 1.0)),  # Mountain Car
        (-1.0, [0.0], 500, (-500.0, 0.0)),  # Acrobot
    ],
)
def test_return_range_of_the_papers_envs(step, ends, horizon, want):
    assert A.return_range(step, ends, horizon) == pytest.approx(want)


def test_normalise_maps_the_range_to_0_1_and_rejects_an_empty_range():
    assert np.allclose(A.normalise([-1.99, 1.0, -0.495], -1.99, 1.0), [0.0, 1.0, 0.5])
    with pytest.raises(ValueError, match="high > low"):
        A.normalise([1.0], 2.0, 2.0)
    with pytest.raises(ValueError, match="horizon"):
        A.return_range(-1.0, [0.0], 0)


# --- IQM ---------------------------------------------------------------------------------------


def test_iqm_of_hand_computed_arrays():
    # pooled 1..8: trim 2 from each end -> mean(3, 4, 5, 6) = 4.5
    s = np.array([[1.0, 5.0], [2.0, 6.0], [3.0, 7.0], [4.0, 8.0]])
    assert A.iqm(s) == 4.5
    # an outlier does not move the IQM as it moves the mean
    assert A.iqm([[0.0], [1.0], [1.0], [1000.0]]) == 1.0
    # NaN padding (a task with fewer runs) is left out
    assert A.iqm(A.score_matrix([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]])) == 4.5
    assert A.score_matrix([[1.0], [2.0, 3.0]]).shape == (2, 2)
    assert math.isnan(A.iqm(np.full((2, 2), np.nan)))


def test_iqm_ci_is_stratified_seeded_and_degenerate_cases():
    s = np.array([[0.0, 10.0], [1.0, 11.0], [2.0, 12.0], [3.0, 13.0]])
    est, ci = A.iqm_ci(s)
    assert est == A.iqm(s) and ci == A.iqm_ci(s)[1]
    assert ci[0] <= est <= ci[1]
    # stratified: every resample keeps 4 runs of each task, so the pooled IQM stays within the
    # IQMs of the most extreme resamples (all 0s with all 10s .. all 3s with all 13s)
    assert ci[0] >= 5.0 and ci[1] <= 8.0
    assert A.iqm_ci(np.ones((3, 2))) == (1.0, (1.0, 1.0))
    est, ci = A.iqm_ci([[0.2, 0.7]])  # one run per task: nothing to resample
    assert est == pytest.approx(0.45) and all(math.isnan(x) for x in ci)


def test_iqm_ci_covers_a_known_truth_near_nominal():
    """Four tasks, normal runs with different means; the truth is the IQM of their equal-weight
    mixture (from 4 million draws). 300 replicates of 10 runs x 4 tasks."""
    mus = np.array([0.0, 0.5, 1.0, 3.0])
    rng = np.random.default_rng(7)
    truth = stats.trim_mean(rng.normal(mus, 1.0, size=(1_000_000, 4)).ravel(), 0.25)
    reps = 300
    hit = 0
    for r in range(reps):
        s = rng.normal(mus, 1.0, size=(10, 4))
        _, (lo, hi) = A.iqm_ci(s, seed=r, n_resamples=1000)
        hit += lo <= truth <= hi
    # the percentile bootstrap at 40 runs covers a little under 95 % (90 % here, 92 % with
    # another seed); 300 replicates give a Monte Carlo SE of about 1.5 %
    assert 0.88 <= hit / reps <= 0.99, hit / reps


# --- probability of improvement -----------------------------------------------------------------


def test_probability_of_improvement_hand_computed():
    # x = [1, 2], y = [2, 0]: pairs 1>2 no, 1>0 yes, 2=2 half, 2>0 yes -> 2.5 / 4
    assert A.prob_improvement([[1.0], [2.0]], [[2.0], [0.0]]) == 0.625
    # the mean over tasks: task 1 as above, task 2 x always below -> (0.625 + 0) / 2
    x = np.array([[1.0, 0.0], [2.0, 0.0]])
    y = np.array([[2.0, 1.0], [0.0, 1.0]])
    assert A.prob_improvement(x, y) == pytest.approx(0.3125)
    assert A.prob_improvement(y, x) == pytest.approx(1 - 0.3125)  # P(X>Y) + P(Y>X) + P(=) = 1
    # a task that one method did not run is left out
    assert A.prob_improvement([[1.0, np.nan]], [[0.0, 5.0]]) == 1.0
    with pytest.raises(ValueError, match="tasks"):
        A.prob_improvement(np.ones((2, 2)), np.ones((2, 3)))


def test_probability_of_improvement_is_1_when_td_dominates_and_half_when_tied():
    td = np.array([[0.9, 0.8], [0.95, 0.85], [1.0, 0.9]])
    rg = td - 0.5
    assert A.prob_improvement_ci(td, rg) == (1.0, (1.0, 1.0))
    assert A.prob_improvement_ci(rg, td) == (0.0, (0.0, 0.0))
    tie = A.prob_improvement_ci(np.ones((3, 2)), np.ones((3, 2)))
    assert tie == (0.5, (0.5, 0.5))


def test_probability_of_improvement_ci_covers_a_known_truth_near_nominal():
    """X ~ N(mu_j + d, 1), Y ~ N(mu_j, 1): P(X > Y) = Phi(d / sqrt 2) on every task."""
    d = 0.6
    truth = stats.norm.cdf(d / math.sqrt(2))
    mus = np.array([0.0, 2.0, -1.0, 5.0])
    rng = np.random.default_rng(5)
    reps, hit = 300, 0
    for r in range(reps):
        x = rng.normal(mus + d, 1.0, size=(10, 4))
        y = rng.normal(mus, 1.0, size=(10, 4))
        est, (lo, hi) = A.prob_improvement_ci(x, y, seed=r, n_resamples=1000)
        assert lo <= est <= hi
        hit += lo <= truth <= hi
    assert 0.88 <= hit / reps <= 0.99, hit / reps
