"""The confirmatory protocol's rules on simulated runs whose truth is known (issue 32).

The thesis as a joint event over pairs (finding 2), contradiction reachable through each paired
claim's SESOI (finding 3), one Holm family over every test of a report in both directions
(finding 4), the paired estimand exact under skewed and heavy-tailed nulls (finding 8), and
the association form of "a low loss does not indicate a good policy". Seeded, vectorised.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from tdrg.report import claims, stats, verdicts
from tdrg.report.stats import CON, INC, INCONCLUSIVE, REP

R = 2000
MC = 3 * math.sqrt(0.05 * 0.95 / R)
"""Three Monte Carlo standard errors of a 5 % rate over R replicates."""


def rng(tag: int) -> np.random.Generator:
    return np.random.default_rng(3200 + tag)


def share(codes: np.ndarray, code: int) -> float:
    return float(np.mean(codes == code))


# --- finding 2: the thesis as a joint event over pairs --------------------------------------


def test_disjoint_effects_never_reproduce_the_joint_thesis_though_each_part_holds():
    """The issue's constructed case: RG's loss far lower in pairs 1-5, its policy far worse in
    pairs 6-10. Each part alone has a positive mean difference in every replicate; no pair
    shows both, so the joint claim is contradicted, never reproduced."""
    g = rng(1)
    n = 10
    loss_gap = np.where(np.arange(n) < 5, 10.0, -0.1) + g.normal(0, 0.01, (R, n))  # TD - RG
    reward_gap = np.where(np.arange(n) < 5, -0.1, 10.0) + g.normal(0, 0.01, (R, n))  # TD - RG
    assert np.all(loss_gap.mean(axis=1) > 0) and np.all(reward_gap.mean(axis=1) > 0)
    events = np.stack([loss_gap > 0, reward_gap > 0], axis=2)  # RG lower loss, RG worse
    k = np.all(events, axis=2).sum(axis=1)
    assert np.all(k == 0)
    codes = stats.typical_codes(k, n, 0.2)["code"]
    assert share(codes, REP) == 0.0
    d = stats.joint(events[0], 0.2)
    assert d.verdict == stats.INCONCLUSIVE and d.numbers["k"] == 0 and d.numbers["each"] == [5, 5]
    twice = stats.joint(np.concatenate([events[0], events[1]]), 0.2)  # 0 of 20: 0.8^20 < 5 %
    assert twice.verdict == stats.CONTRADICTED
    none = stats.joint(np.zeros((0, 2), bool), 0.2)  # a group without pairs
    assert none.verdict == stats.INCONCLUSIVE and none.numbers["n"] == 0


def _joint_codes(p_each: float, rho_dis: float, n: int, sesoi: float, g) -> np.ndarray:
    """Two per-pair events, each with probability p_each; with probability rho_dis a pair's
    second event is drawn to avoid the first (disjointness), else independently."""
    a = g.random((R, n)) < p_each
    b_ind = g.random((R, n)) < p_each
    b = np.where(g.random((R, n)) < rho_dis, ~a & (g.random((R, n)) < p_each / (1 - p_each)), b_ind)
    k = (a & b).sum(axis=1)
    return stats.typical_codes(k, n, sesoi)["code"]


@pytest.mark.parametrize("n", (5, 10, 20, 40, 80))
def test_joint_error_rates_at_the_boundary_share(n):
    """True joint share exactly the SESOI share (0.2): neither verdict above 5 % (+ MC)."""
    g = rng(2 + n)
    codes = _joint_codes(math.sqrt(0.2), 0.0, n, 0.2, g)
    assert share(codes, REP) <= 0.05 + MC and share(codes, CON) <= 0.05 + MC


def test_joint_converges_to_the_truth():
    g = rng(3)
    ns = (10, 20, 40, 80, 160)
    up = [share(_joint_codes(math.sqrt(0.5), 0.0, n, 0.2, g), REP) for n in ns]  # share 0.5
    down = [share(_joint_codes(0.5, 1.0, n, 0.2, g), CON) for n in ns]  # disjoint: share 0
    assert up[-1] >= 0.99 and up[-1] >= up[0] + 0.3, up
    assert down[-1] >= 0.99, down


def test_the_central_thesis_claims_are_joint_over_loss_and_policy():
    by = {c.id: c for c in claims.load()}
    for cid in ("central_thesis_gridworld", "central_thesis_cartpole"):
        c = by[cid]
        assert c.kind == "joint" and (c.a, c.b) == ("rg", "td")
        assert [e["metric"] for e in c.events] == ["final_loss", "final_reward"]
        assert all(e["direction"] == "less" for e in c.events)
        assert 0 < c.sesoi_value < 1 and c.sesoi["reason"]


# --- finding 3: contradiction reachable through the SESOI -----------------------------------


def test_a_true_zero_effect_is_contradicted_with_probability_to_one():
    """Median 0, SESOI 0.5 sd: P(contradicted) grows to 1 with n; with no SESOI (the old rule)
    it stays near 5 % at every n, however many runs."""
    g = rng(4)
    ns = (8, 20, 50, 100, 200)
    d = g.normal(0, 1, (R, ns[-1]))
    con = [share(stats.sign_test_codes(d[:, :n], 0.5)["code"], CON) for n in ns]
    old = [share(stats.sign_test_codes(d[:, :n], 0.0)["code"], CON) for n in ns]
    assert con[-1] >= 0.95 and con == sorted(con), con
    assert max(old) <= 0.05 + MC, old


@pytest.mark.parametrize("n", (5, 10, 20, 50))
def test_sesoi_rule_error_rates(n):
    """At the SESOI (median = 0.5): contradicted at most 5 %; clearly above it (median 1.5):
    contradicted at most 5 %; at 0 reproduced at most 5 %."""
    g = rng(5 + n)
    at = stats.sign_test_codes(g.normal(0.5, 1, (R, n)), 0.5)["code"]
    above = stats.sign_test_codes(g.normal(1.5, 1, (R, n)), 0.5)["code"]
    zero = stats.sign_test_codes(g.normal(0.0, 1, (R, n)), 0.5)["code"]
    assert share(at, CON) <= 0.05 + MC
    assert share(above, CON) <= 0.05 + MC
    assert share(zero, REP) <= 0.05 + MC


def test_a_real_but_trivial_effect_is_contradicted_and_says_so():
    d = stats.paired(np.full(30, 0.1) + np.linspace(-0.01, 0.01, 30), np.zeros(30), sesoi=0.5)
    assert d.verdict == stats.CONTRADICTED and d.p_reproduce < 0.05 and d.numbers["trivial"]


def test_every_paired_claim_declares_a_sesoi_with_its_reason():
    for c in claims.load():
        if c.kind == "paired" and c.direction != "greater_equal":
            assert c.sesoi_value > 0 and len(c.sesoi["reason"]) > 20, c.id
        if c.kind == "paired" and c.direction == "greater_equal":
            assert c.margin and c.margin > 0, c.id  # the margin is its SESOI


# --- finding 8: the paired estimand, exact under skewed and heavy-tailed nulls --------------

MEDIAN_ZERO_NULLS = {
    "right-skewed exponential": lambda g, s: g.exponential(1, s) - math.log(2),
    "left-skewed exponential": lambda g, s: math.log(2) - g.exponential(1, s),
    "lognormal sigma 1": lambda g, s: g.lognormal(0, 1, s) - 1.0,
    "Cauchy": lambda g, s: g.standard_cauchy(s),
    "t with 1.5 df": lambda g, s: g.standard_t(1.5, s),
    "bimodal 50/50": lambda g, s: np.where(g.random(s) < 0.5, -1.0, 4.0) * g.uniform(0.5, 1, s),
}


@pytest.mark.parametrize("name", sorted(MEDIAN_ZERO_NULLS))
@pytest.mark.parametrize("n", (5, 8, 10, 16, 30))
def test_paired_rule_holds_its_level_under_skewed_and_heavy_tailed_nulls(name, n):
    """The median difference is 0: false reproductions and false contradictions each at most
    5 % (+ MC), whatever the skew or tails (the sign test is exact for its estimand)."""
    g = rng(100 + n)
    d = MEDIAN_ZERO_NULLS[name](g, (R, n))
    codes = stats.sign_test_codes(d)["code"]
    assert share(codes, REP) <= 0.05 + MC and share(codes, CON) <= 0.05 + MC, name


def test_the_mean_cannot_be_tested_at_these_n_and_the_rule_tests_the_median():
    """A mean-zero right-skewed difference (TD worse in most pairs, far better in a few): a
    studentized test of the mean (one-sided t) gives false 'TD worse' in over 10 % at n = 8, so
    the rule's estimand is the median, stated on the page; it reads this truth as TD worse in
    most pairs (median -0.31), more often as n grows."""
    g = rng(7)
    d = g.exponential(1, (R, 30)) - 1.0
    n = 8
    t = d[:, :n].mean(axis=1) / (d[:, :n].std(axis=1, ddof=1) / math.sqrt(n))
    assert np.mean(sps.t.cdf(t, n - 1) < 0.05) > 0.10
    con8 = share(stats.sign_test_codes(d[:, :8])["code"], CON)
    con30 = share(stats.sign_test_codes(d)["code"], CON)
    assert con30 > con8 + 0.1


# --- finding 4: one Holm family over every test of the report -------------------------------


def _null_report(g) -> list[stats.Decision]:
    """One report's decisions where no claim holds: each rule at its boundary, where both the
    claim and its negation are false or untestable (any verdict is a false one)."""
    out = []
    for n in (5, 8, 10, 14, 20, 30):  # paired / trend: median 0, no SESOI
        r = stats.sign_test_codes(g.normal(0, 1, n))
        out.append((r["p_rep"], r["p_con"]))
    for n in (5, 10, 20, 40):  # typical: share 1/2
        r = stats.typical_codes(g.binomial(n, 0.5), n)
        out.append((r["p_rep"], r["p_con"]))
    for n in (10, 14, 20, 40, 80):  # all: exception rate 0.2
        r = stats.all_codes(g.binomial(n, 0.2), n)
        out.append((r["p_rep"], r["p_con"]))
    for n in (5, 10, 20):  # value on the band's edge
        r = stats.equivalence_codes(g.normal(-0.18, 0.02, n), -0.2, 0.02)
        out.append((r["p_rep"], r["p_con"]))
    for n in (10, 20):  # McNemar, no difference
        x, y = g.random(n) < 0.4, g.random(n) < 0.4
        r = stats.mcnemar_codes(np.sum(x & ~y), np.sum(~x & y))
        out.append((r["p_rep"], r["p_con"]))
    for n in (5, 10, 20, 40):  # joint at its share
        r = stats.typical_codes(g.binomial(n, 0.2), n, 0.2)
        out.append((r["p_rep"], r["p_con"]))
    return [
        stats.Decision(
            stats.REPRODUCED if pr < 0.05 else stats.CONTRADICTED if pc < 0.05 else INCONCLUSIVE,
            p_reproduce=float(pr),
            p_contradict=float(pc),
        )
        for pr, pc in out
    ]


def _false_verdicts(ds: list[stats.Decision], c: claims.Claim) -> tuple[int, int]:
    """(false verdicts after the report's Holm, uncorrected) over one null report."""
    rows = [
        verdicts.Verdict(c, f"g{i % 4}", d.verdict, "", "", group_key=f"g{i % 4}", decision=d)
        for i, d in enumerate(ds)
    ]
    raw = sum(1 for r in rows if r.verdict != INCONCLUSIVE)
    verdicts.apply_holm(rows)
    return sum(1 for r in rows if r.verdict != INCONCLUSIVE), raw


def test_the_reports_familywise_error_rate_holds_when_no_claim_holds():
    """Over 1000 simulated null reports of 24 claims (48 tests), P(any false verdict) is at most
    5 % (+ MC) after one Holm family; uncorrected it is far above (the old policy left every
    reproduction uncorrected)."""
    g = rng(8)
    c = claims.load()[2]
    reps = 1000
    got = [_false_verdicts(_null_report(g), c) for _ in range(reps)]
    holm = np.array([h for h, _ in got])
    raw = np.array([r for _, r in got])
    mc = 3 * math.sqrt(0.05 * 0.95 / reps)
    assert np.mean(holm > 0) <= 0.05 + mc, np.mean(holm > 0)
    assert np.mean(holm) <= 0.06 + mc  # the expected number of false verdicts, about 0.05
    assert np.mean(raw > 0) >= 0.3 and np.mean(raw) >= 0.3, (np.mean(raw > 0), np.mean(raw))


def test_rate_rules_p_values_agree_with_their_verdicts():
    """Holm needs real p-values: the rate rule's TOST p is below 5 % exactly where its 90 %
    interval lies inside the band (and its p against where it is contradicted)."""
    for n in (10, 40, 200):
        k = np.arange(n + 1)
        r = stats.rate_codes(k, n, 38, 80)
        assert np.array_equal(r["p_rep"] < 0.05, r["code"] == REP), n
        assert np.all((r["p_con"] < 0.05) == (r["code"] == CON)), n


# --- the association form ---------------------------------------------------------------------


@pytest.mark.parametrize("n", (8, 20, 40))
def test_association_holds_its_level_under_independence_with_ties(n):
    """Log loss continuous, reward bimodal (many ties: good / bad policies), independent:
    neither verdict above 5 % (+ MC over 500 replicates)."""
    g = rng(9 + n)
    reps = 500
    mc = 3 * math.sqrt(0.05 * 0.95 / reps)
    codes = []
    for i in range(reps):
        x = g.normal(-5, 2, n)
        y = np.where(g.random(n) < 0.5, 0.95, -1.0)
        d = stats.spearman_p(x, y, seed=i, draws=1000)
        codes.append(CON if d[2] < 0.05 else REP if d[1] < 0.05 else INC)
    codes = np.array(codes)
    assert share(codes, REP) <= 0.05 + mc and share(codes, CON) <= 0.05 + mc


def test_association_finds_a_lower_loss_with_a_worse_policy():
    """Half the runs (RG) at loss 1e-9 with a bad policy in 60 %, half (TD) at 1e-5, good:
    rho(log loss, reward) > 0 is reproduced; mirrored data contradict it."""
    g = rng(10)
    n = 20
    x = np.r_[g.normal(-9, 0.3, n), g.normal(-5, 0.3, n)]
    y = np.r_[np.where(g.random(n) < 0.6, -1.0, 0.95), np.full(n, 0.95)]
    assert stats.association(x, y).verdict == stats.REPRODUCED
    assert stats.association(x, -y).verdict == stats.CONTRADICTED
    lo, hi = stats.association(x, y).numbers["ci"]
    assert 0 < lo < hi < 1


# --- finding 5: robustness at each noise scale alpha > 0 ------------------------------------


def test_almost_all_counts_each_alpha_above_zero():
    b = np.zeros((1, 5))
    assert stats.almost_all(np.array([[1.0, 1, 1, 1, -1]]), b)[0]  # 4 of 5 alphas
    assert not stats.almost_all(np.array([[1.0, 1, 1, -1, -1]]), b)[0]  # 3 of 5
    assert not stats.almost_all(np.array([[1.0, 1, 1, 1, 0]]) * 0, b)[0]  # ties are not above
    assert stats.almost_all(np.array([[1.0, 1, 1, 1, np.nan]]), b)[0]  # 4 of 4 finite
    assert not stats.almost_all(np.full((1, 5), np.nan), b)[0]


def test_a_tie_at_the_reward_floor_is_not_above():
    """The settled tie rule: where both policies sit at the reward floor (Grid World's -1 at
    the largest alphas) TD is not "higher", and that alpha counts against the pair. TD above at
    the 8 smaller of 11 alphas and tied at the floor at the 3 largest: 8/11 < 80 %, not counted;
    tied at 2 only: 9/11, counted."""
    rg = np.full((1, 11), -1.0)
    td = np.where(np.arange(11) < 8, 0.95, -1.0)[None]
    assert not stats.almost_all(td, rg)[0]
    td[0, 8] = 0.5
    assert stats.almost_all(td, rg)[0]


def _noise_pairs(g, n: int, gap: np.ndarray, sd: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """n pairs of reward curves over 12 alphas > 0: TD = RG + gap (per alpha) + noise."""
    rg = g.normal(0, 1, (n, 1)) + g.normal(0, sd, (n, gap.size))
    return rg + gap + g.normal(0, sd, (n, gap.size)), rg


def test_per_alpha_rule_reads_each_noise_scale_not_their_mean():
    """TD far above RG at the 4 smallest alphas, a little below at the 8 others: the mean over
    alphas favours TD in every pair (the old robust_mean reading), but at almost all noise
    scales RG is above, so the `all` rule contradicts and `typical` never reproduces."""
    g = rng(11)
    gap = np.r_[np.full(4, 3.0), np.full(8, -0.3)]
    td, rg = _noise_pairs(g, 20, gap)
    assert np.all((td - rg).mean(axis=1) > 0)
    hit = stats.almost_all(td, rg)
    assert hit.sum() == 0
    assert stats.all_or_none(int((~hit).sum()), hit.size).verdict == stats.CONTRADICTED
    assert stats.typical(int(hit.sum()), hit.size).verdict == stats.CONTRADICTED


def test_per_alpha_rule_converges_to_the_truth():
    """No difference at any alpha: a pair is above at 80 % of 12 alphas with P(Bin(12, ½) ≥ 10)
    = 0.019, so the `all` reading is contradicted with probability → 1; TD above RG by 3 noise
    sd at every alpha: reproduced once there are 14 pairs or more."""
    g = rng(12)
    reps = 300
    none = [stats.almost_all(*_noise_pairs(g, 20, np.zeros(12))) for _ in range(reps)]
    con = np.mean(
        [stats.all_or_none(int((~h).sum()), h.size).verdict == stats.CONTRADICTED for h in none]
    )
    assert con >= 0.99
    clear = [stats.almost_all(*_noise_pairs(g, 14, np.full(12, 0.45))) for _ in range(reps)]
    rep = np.mean(
        [stats.all_or_none(int((~h).sum()), h.size).verdict == stats.REPRODUCED for h in clear]
    )
    assert rep >= 0.9, rep


def test_robustness_claims_compare_rewards_per_alpha_not_decrements():
    for c in claims.load():
        assert c.metric not in ("robust_decrement", "robust_mean"), c.id
        robust = c.id.startswith(("td_more_robust_", "td_higher_under_noise_"))
        if robust and c.kind != "conjunction":
            assert c.kind == "per_alpha" and (c.a, c.b) == ("td", "rg"), c.id


# --- finding 8: "all the models / all the states around X" on every one ------------------------


def test_all_models_around_x_is_checked_on_every_model_not_their_mean():
    """The issue's case: half the TD models at V_pT = -20, half at -40 (n = 14). Their mean is
    -30, so the old equivalence on the mean reproduced "around -30"; no model is within ±5, so
    the claim on every model is contradicted."""
    v = np.r_[np.full(7, -20.0), np.full(7, -40.0)] + np.linspace(-0.5, 0.5, 14)
    assert stats.equivalence(v, -30.0, 5.0).verdict == stats.REPRODUCED  # the mean's reading
    inside = (v > -35) & (v < -25)
    assert stats.all_or_none(int((~inside).sum()), v.size).verdict == stats.CONTRADICTED
    by = {c.id: c for c in claims.load()}
    assert by["td_vpt_cartpole"].condition == "V_pT > -35 and V_pT < -25"


# --- finding 3 for binary outcomes on pairs: McNemar with a SESOI -----------------------------


def _mcnemar_sesoi_codes(p10: float, p01: float, n: int, g, reps: int = R) -> np.ndarray:
    draws = g.multinomial(n, [p10, p01, 1 - p10 - p01], size=reps)
    return stats.mcnemar_codes(draws[:, 0], draws[:, 1], n, 0.15)["code"]


@pytest.mark.parametrize("n", (10, 20, 80, 200))
def test_mcnemar_sesoi_holds_its_level_at_the_sesoi(n):
    """RG bad-only in 20 % of pairs, TD bad-only in 5 %: the difference is exactly the SESOI
    0.15, so a contradiction is false; so is a reproduction when there is no difference."""
    g = rng(13 + n)
    assert share(_mcnemar_sesoi_codes(0.20, 0.05, n, g), CON) <= 0.05 + MC
    assert share(_mcnemar_sesoi_codes(0.24, 0.24, n, g), REP) <= 0.05 + MC


def test_mcnemar_with_a_sesoi_contradicts_a_null_effect_with_probability_to_one():
    """Each method bad in 40 % of runs independently (no difference): P(contradicted) grows to
    1 with n, where the old McNemar (contradicted only by a reverse effect) stays near 0."""
    g = rng(14)
    ns = (20, 80, 200, 400)
    con = [share(_mcnemar_sesoi_codes(0.24, 0.24, n, g, 500), CON) for n in ns]
    assert con[-1] >= 0.95 and con[0] < con[-1], con
    draws = g.multinomial(400, [0.24, 0.24, 0.52], size=500)
    old = stats.mcnemar_codes(draws[:, 0], draws[:, 1])["code"]
    assert share(old, CON) <= 0.05 + 3 * math.sqrt(0.05 * 0.95 / 500)
    assert stats.mcnemar([True] * 38 + [False] * 42, [False] * 80, 0.15).verdict == stats.REPRODUCED


# --- finding 9: optional stopping -------------------------------------------------------------

LOOKS = (8, 14, 30)
"""The issue's loop: judge at 8, inconclusive → "needs N" → judge again at 14, then 30."""


def _growing_group_loop(d: np.ndarray) -> np.ndarray:
    """The old advice (`experiment.trials.quick=N`): the same group grows and is judged again
    at each look; reproduced if any look reproduces."""
    hit = np.zeros(d.shape[0], bool)
    for n in LOOKS:
        hit |= stats.sign_test_codes(d[:, :n])["code"] == REP
    return hit


def _fresh_study_loop(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The report's advice now: each look is a new study on fresh seeds (disjoint columns of
    d), judged alone; the first declared study decides the claim, the later ones are shown as
    its replications. Returns (the deciding study reproduced, some study reproduced)."""
    start, any_hit, studies = 0, np.zeros(d.shape[0], bool), []
    for n in LOOKS:
        studies.append(stats.sign_test_codes(d[:, start : start + n])["code"] == REP)
        start += n
    for s in studies:
        any_hit |= s
    return studies[0], any_hit


def test_the_recommended_loop_keeps_the_deciding_verdict_at_its_level():
    """At a true null (median difference 0), the old loop over one growing group reproduces
    far more often than 5 % (the issue measured 10.8 % at looks 8, 14, 30); with the report's
    rule, a new study per look and the first declared one deciding, the deciding verdict's
    false reproductions stay at most 5 %. Reading "any study reproduced" as the answer would
    not (so the report marks later studies as replications and never lets them decide)."""
    g = rng(90)
    d = g.normal(0.0, 1.0, (R, sum(LOOKS)))
    old = float(_growing_group_loop(d).mean())
    deciding, any_study = (float(x.mean()) for x in _fresh_study_loop(d))
    assert old > 0.05 + MC, old
    assert deciding <= 0.05 + MC, deciding
    assert any_study > deciding  # the forking that the replication label rules out


def test_a_later_study_of_the_same_claim_is_marked_a_replication():
    c = claims.load()[2]
    rows = []
    for study in ("late", "early", ""):
        d = stats.Decision(stats.REPRODUCED, p_reproduce=0.001, p_contradict=0.9)
        v = verdicts.Verdict(c, study, stats.REPRODUCED, "", "", group_key=study, decision=d)
        v.study = study
        rows.append(v)
    plans = {"early": {"declared": "2026-01-01T00:00:00Z"}, "late": {"declared": "2026-02-01"}}
    verdicts._mark_replications(rows, plans)
    assert rows[0].replicates == "early" and "replication of study early" in rows[0].reason
    assert rows[1].replicates == "" and rows[2].replicates == ""


def test_a_condition_on_a_metric_the_runs_never_logged_is_judged_on_none():
    """Runs of code older than a metric have no value for it: such a run is not counted as
    failing the condition (which would read "contradicted"); the group is judged on none."""
    from tdrg.report import verdicts

    q = pd.DataFrame({"final_reward": [1.0, 0.5]}, index=["r1", "r2"])
    assert verdicts._unlogged(q, "terminal_bsg_share_mean > 0.5") == ["terminal_bsg_share_mean"]
    q["terminal_bsg_share_mean"] = [np.nan, 0.7]
    assert verdicts._unlogged(q, "terminal_bsg_share_mean > 0.5") == []  # logged by one: judged
    assert verdicts._unlogged(q, "final_reward > 0") == []
