"""A claim judges runs by their config, not their tag: a hand-run sweep with a preset's config
matches that preset; an override makes it another config. Holm and the power lines (fast)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tdrg.report import bad_share, claims, groups, power, stats, verdicts
from tdrg.report.query import Store
from tdrg.run import manifest


def hand(*overrides: str) -> dict[str, str]:
    """The numbers-defining params a hand-run `python -m tdrg.train` with these overrides logs."""
    return groups._numbers(manifest._params(list(overrides)))


@pytest.mark.parametrize(
    "overrides, experiment",
    [
        (("env=cartpole", "method=td"), "td_vs_rg_cartpole"),
        (("env=cartpole", "method=rg", "gamma=0.8"), "cartpole_gamma08"),
        (("env=gridworld", "method=td"), "td_vs_rg_gridworld"),
    ],
)
def test_a_hand_run_sweep_has_its_presets_config(overrides, experiment):
    method = overrides[1].split("=")[1]
    ref = groups.preset_params(experiment, "quick", method)
    assert ref is not None and not groups.differences(hand(*overrides), ref)


def test_an_override_is_another_config_and_names_itself():
    ref = groups.preset_params("td_vs_rg_cartpole", "quick", "td")
    diff = groups.differences(hand("env=cartpole", "method=td", "train.steps=40"), ref)
    assert diff == {"train.steps": "40"}
    assert groups.differences(hand("env=cartpole", "method=td", "gamma=0.8"), ref)


def test_a_preset_that_fixes_its_method_matches_only_that_method():
    assert groups.preset_methods("bsg_gridworld") == ("bsg",)
    assert set(groups.preset_methods("td_vs_rg_gridworld")) == {"td", "rg"}


def test_holm_is_one_family_over_both_directions_of_every_group():
    """Two groups, three rows: all six p-values (for and against) are one Holm family, so a lone
    reproduction at p = 0.02 and a lone contradiction at p = 0.04 both fall; 0.001 stands."""
    c = claims.load()[2]
    rows = []
    for key, verdict, p_rep, p_con in (
        ("g1", stats.REPRODUCED, 0.001, 0.9),
        ("g1", stats.REPRODUCED, 0.02, 0.7),
        ("g2", stats.CONTRADICTED, 0.8, 0.04),
    ):
        d = stats.Decision(verdict, p_reproduce=p_rep, p_contradict=p_con)
        rows.append(verdicts.Verdict(c, key, verdict, "", "", group_key=key, decision=d))
    fam = verdicts.apply_holm(rows)
    assert fam == {"g1": 4, "g2": 2} and verdicts.family_size(fam) == 6
    assert rows[0].verdict == stats.REPRODUCED and rows[0].p_holm_rep == pytest.approx(0.006)
    assert rows[1].verdict == stats.INCONCLUSIVE and rows[1].p_holm_rep == pytest.approx(0.1)
    assert "reproduced alone (p=0.02) but not after Holm over its family's 6 tests" in (
        rows[1].reason
    )
    assert rows[2].verdict == stats.INCONCLUSIVE and rows[2].p_holm == pytest.approx(0.16)
    assert "contradicted alone (p=0.04)" in rows[2].reason


def test_a_study_is_its_own_holm_family():
    """A confirmatory study's rows and the exploratory rows are two families: the same p-values
    judged in one family of 4 and one of 2 (not one of 6)."""
    c = claims.load()[2]
    rows = []
    for key, study, p_rep in (("g1", "s1", 0.001), ("g1", "s1", 0.02), ("g2", "", 0.02)):
        d = stats.Decision(stats.REPRODUCED, p_reproduce=p_rep, p_contradict=0.9)
        v = verdicts.Verdict(c, key, stats.REPRODUCED, "", "", group_key=key, decision=d)
        v.study = study
        rows.append(v)
    fam = verdicts.apply_holm(rows)
    assert fam == {"g1": 4, "g2": 2}
    assert rows[1].p_holm_rep == pytest.approx(0.06)  # 3 x 0.02 in the study's 4 tests
    assert rows[2].p_holm_rep == pytest.approx(0.04) and rows[2].verdict == stats.REPRODUCED


def test_an_all_claims_bound_is_the_tightest_the_papers_count_rules_out():
    """Issue 32 finding 6: "TD learns all good policies" (0 of 80) was reproduced with 12
    failures in 100 at the bound 0.2; the paper's own 80 of 80 rules out 0.05, which 88 of
    100 does not reach (and 0 of 80 does)."""
    assert [stats.all_bound(n) for n in (1, 10, 20, 29, 58, 59, 80)] == [
        0.2, 0.2, 0.2, 0.1, 0.1, 0.05, 0.05,
    ]  # fmt: skip
    assert stats.all_or_none(12, 100, 0.2).verdict == stats.REPRODUCED  # the old rule
    assert stats.all_or_none(12, 100, stats.all_bound(80)).verdict != stats.REPRODUCED
    assert stats.all_or_none(0, 80, stats.all_bound(80)).verdict == stats.REPRODUCED


def test_power_at_the_papers_effect_hand_values():
    by = {c.id: c for c in claims.load()}
    assert power.all_need(0.0, "x", 0.05).n == 59  # 0.95^59 < 0.05 < 0.95^58
    assert power.all_need(0.0, "x").n == 14  # 0.8^14 < 0.05 < 0.8^13
    # planned at realistic records (issue 32 finding 7): 5 % exceptions at the bound 0.2, a
    # quarter of 0.05 for the paper's 80 of 80, 9 in 10 runs for a typical claim
    assert power.need(by["td_bad_count_gridworld"]).n == 160
    assert power.need(by["td_small_loss_gridworld"]).n == 37
    assert power.need(by["bsg_traps_highest"]).n == 11  # at a share of 0.9
    assert power.typical_need(1.0, "x").n == 5  # 0.5^5 < 0.05 < 0.5^4
    assert power.mcnemar_need(1.0, 0.0, "x").n == 5
    # re-stated as typical from the paper's 9 of 10 (issue 32 finding 6): its share 0.9
    assert power.need(by["rg_above_threshold_cartpole"]).n == 11
    assert power.rate_need(9, 10, 0.9, "x").n is None  # the old ±0.15 band: never at n <= 5000


def test_power_after_multiplicity_is_at_bonferronis_level_and_holds_under_holm():
    """A family of m tests: 80 % power at p < 0.05 / m (issue 32 finding 7: bsg_goal_lowest
    "needs 5" alone, but its study's Holm family has 8 tests). Simulated: m / 2 true typical
    claims at the planned n, Holm over their 2 tests each, reproduce each one >= 80 %."""
    by = {c.id: c for c in claims.load()}
    m = power.study_tests("bsg_gridworld", claims.load())
    assert m == 8  # four claims, a test for and one against each
    assert power.typical_need(1.0, "x", level=0.05 / m).n == 8  # 0.5^8 < 0.05/8 < 0.5^7
    alone, family = power.need(by["bsg_goal_lowest"]), power.need(by["bsg_goal_lowest"], None, m)
    assert (alone.n, family.n) == (11, 18) and "0.05 / 8" in family.basis
    rng = np.random.default_rng(5)
    k = rng.binomial(family.n, 0.9, size=(4000, m // 2))  # every claim true at a share of 0.9
    r = stats.typical_codes(k, family.n)
    p = np.stack([r["p_rep"], r["p_con"]], axis=-1).reshape(len(k), m)
    adj = np.array([stats.holm(row) for row in p])
    assert np.mean(adj[:, 0] < stats.ALPHA) >= 0.8  # the first claim reproduced after Holm
    assert np.mean(p[:, 0] < stats.ALPHA / m) >= 0.8  # Bonferroni's: the bound the plan uses


def test_a_conditioned_value_row_asks_for_trials_that_yield_enough_conditioned_runs():
    by = {c.id: c for c in claims.load()}
    c = by["rg_goal_value_gridworld"]  # RG's goal value, over runs that miss the goal
    assert c.condition and c.kind == "value"
    d = stats.Decision(stats.INCONCLUSIVE, numbers={"n": 1})
    v = verdicts.Verdict(c, "g", stats.INCONCLUSIVE, "", "", decision=d, met=(1, 5))
    need = power.need(c, d.numbers, power.study_tests(c.experiment, claims.load())).n
    line = power.needs_line(v)
    assert f"1 of 5 runs here do, so about {5 * need} trials" in line
    assert line.endswith(f"--trials {5 * need} && python -m tdrg.paper --study NAME`")
    assert "a new study on fresh seeds" in line and "experiment.trials" not in line
    v.met = (0, 5)
    assert "none of this group's runs does" in power.needs_line(v)
    assert "--trials" not in power.needs_line(v)
    assert power.conditioned_trials(11, 2, 2) == 11 and power.conditioned_trials(3, 2, 7) == 11


def test_a_trivial_effect_whose_contradiction_falls_under_holm_is_reproduced():
    """A real effect below its SESOI: contradicted alone (p = 0.03, the test for it p = 1e-4).
    In a family of 10 tests the contradiction falls (0.03 x 9 > 0.05) and the test for the
    claim stands (1e-4 x 10), so the row reads reproduced and says why."""
    c = claims.load()[2]
    rows = [
        verdicts.Verdict(
            c,
            "g",
            stats.CONTRADICTED,
            "",
            "",
            group_key="g",
            decision=stats.Decision(stats.CONTRADICTED, p_reproduce=1e-4, p_contradict=0.03),
        )
    ]
    for _ in range(4):
        d = stats.Decision(stats.INCONCLUSIVE, p_reproduce=0.5, p_contradict=0.6)
        rows.append(verdicts.Verdict(c, "g", d.verdict, "", "", group_key="g", decision=d))
    assert verdicts.family_size(verdicts.apply_holm(rows)) == 10
    assert rows[0].verdict == stats.REPRODUCED and "the test for it stands" in rows[0].reason
    assert all(r.verdict == stats.INCONCLUSIVE for r in rows[1:])


@pytest.mark.parametrize(
    "slip, experiment",
    [("0.1", "gridworld_slip"), ("0.2", "gridworld_slip_p02"), ("0.3", "gridworld_slip_p03")],
)
def test_the_slip_sweeps_runs_at_each_p_are_that_ps_preset(slip, experiment):
    """Issue 36 item 1: `make beyond-quick` runs `+experiment=gridworld_slip`, which sweeps
    env.slip over 0.1-0.3 and tags every run gridworld_slip; its runs at 0.2 and 0.3 are the
    p02 / p03 presets' configs and are judged by their claims (they read "not run" before)."""
    import pandas as pd

    params = manifest._params(["+experiment=gridworld_slip", f"env.slip={slip}", "method=td"])
    runs = pd.DataFrame([{"run_id": "r", **{f"params.{k}": v for k, v in params.items()}}])
    f = {"env": "gridworld", "setting": "offline", "gamma": "0.95", "scale": "quick"}
    f |= {"code": "c", "stage": "first", "config": "x", "seeds": "0", "study": ""}
    f["preset"] = "gridworld_slip"
    g = groups._group(f, runs, list(groups.catalog.BEYOND_EXPERIMENTS), {})
    assert g.experiments == [experiment]


def _runs_of(params: dict[str, str], seeds: range, **tags: str) -> pd.DataFrame:
    """Counted runs with `params` (one per seed) and the given `tdrg.*` tags."""
    rows = []
    for s in seeds:
        row = {f"params.{k}": v for k, v in params.items()} | {"params.seed": str(s)}
        row |= {"run_id": f"r{s}", "status": "FINISHED", "tags.tdrg.run_key": f"k{s}{params}"}
        row |= {"start_time": pd.Timestamp(s, unit="s")}
        row |= {f"tags.tdrg.{k}": v for k, v in tags.items()}
        rows.append(row)
    return pd.DataFrame(rows)


def test_a_sensitivity_setting_with_a_presets_config_is_judged_as_that_preset() -> None:
    """Issue 33: gridworld_sensitivity's steps_paper runs (quick tag, train.steps=30000) have
    the paper-scale td_vs_rg_gridworld config: judged as it at paper scale; its base setting as
    the quick preset; a setting no preset has (lr_high) as none."""
    from tdrg import catalog

    quick = catalog.preset_params("gridworld_sensitivity", "quick", "rg")
    tags = {"experiment": "gridworld_sensitivity", "scale": "quick", "seed_base": "100"}
    settings = {
        "steps_paper": quick | {"train.steps": "30000"},
        "base": quick,
        "lr_high": quick | {"train.lr": "0.0003"},
    }
    frames = [
        _runs_of(p, range(100 + 10 * i, 102 + 10 * i), **tags, code_version=f"c{i}")
        for i, p in enumerate(settings.values())
    ]
    by_steps = {
        g.runs["params.train.steps"].iloc[0] + g.runs["params.train.lr"].iloc[0]: g
        for g in groups.groups(Store("sqlite:///unused.db", pd.concat(frames, ignore_index=True)))
    }
    paper, base, lr = by_steps["300000.0001"], by_steps["200000.0001"], by_steps["200000.0003"]
    both = ["td_vs_rg_gridworld", "rg_then_td"]  # RG's config is also rg_then_td's first stage
    assert paper.experiments == both and paper.fields["scale"] == "paper"
    assert paper.overrides == {} and "tagged quick" in paper.label
    assert base.experiments == both and base.fields["scale"] == "quick"
    assert lr.experiments == [] and lr.fields["scale"] == "quick"
    # the sensitivity figure names what each setting changes from its own preset
    changes = [bad_share._from_study_preset(g) for g in (paper, base, lr)]
    assert changes == [{"train.steps": "30000"}, {}, {"train.lr": "0.0003"}]
    # a paper preset's own runs, with an override that makes them its paper-scale config
    own = _runs_of(quick | {"train.steps": "30000"}, range(3), experiment="td_vs_rg_gridworld")
    (g,) = groups.groups(Store("sqlite:///unused.db", own.assign(**{"tags.tdrg.scale": "quick"})))
    assert g.experiments == ["td_vs_rg_gridworld"] and g.fields["scale"] == "paper"
