"""Grid World's bad share over training: the Clopper–Pearson band, the curve on runs whose
outcomes are known, the paper's marks from the claims, and the sensitivity rule's power."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from tdrg.report import bad_share, claims
from tdrg.report.query import Store


def _exact_coverage(p: float, n: int) -> float:
    """P(the interval of k ~ Bin(n, p) holds p), summed exactly over k."""
    return sum(
        stats.binom.pmf(k, n, p)
        for k in range(n + 1)
        if (lambda lo, hi: lo <= p <= hi)(*bad_share.clopper_pearson(k, n))
    )


@pytest.mark.parametrize("n", [8, 20, 80])
@pytest.mark.parametrize("p", [0.05, 0.475, 0.8])
def test_clopper_pearson_covers_the_true_share_at_least_95_percent(p: float, n: int) -> None:
    assert _exact_coverage(p, n) >= 0.95


def test_clopper_pearson_simulated_coverage_and_edges() -> None:
    rng = np.random.default_rng(0)
    k = rng.binomial(20, 0.48, size=4000)
    inside = [lo <= 0.48 <= hi for lo, hi in (bad_share.clopper_pearson(int(x), 20) for x in k)]
    assert np.mean(inside) >= 0.94  # exact intervals are conservative; 4000 draws: SE 0.004
    lo, hi = bad_share.clopper_pearson(0, 8)
    assert lo == 0.0 and 0.3 < hi < 0.4  # 0 of 8: upper bound 1 - 0.025^(1/8) = 0.369
    assert np.isnan(bad_share.clopper_pearson(0, 0)[0])


def _store(outcomes: dict[str, tuple[str, list[float]]], status: dict[str, str] | None = None):
    """Runs with a known success_rate history at steps 0, 100, 200, ..."""
    status = status or {}
    rows, hist = [], {}
    for rid, (meth, vals) in outcomes.items():
        rows.append(
            {
                "run_id": rid,
                "status": status.get(rid, "FINISHED"),
                "tags.tdrg.method": meth,
                "params.method.name": meth,
                "tags.tdrg.status_reason": "DivergedError: loss" if rid in status else "",
            }
        )
        steps = np.arange(len(vals)) * 100
        hist[rid] = {"success_rate": (steps, np.asarray(vals, float))}
    return Store("sqlite:///x.db", pd.DataFrame(rows), hist)


def test_curve_counts_the_bad_trials_at_each_step() -> None:
    store = _store(
        {
            "a": ("rg", [1, 1, 0, 0]),  # turns bad at step 200
            "b": ("rg", [1, 0, 0, 1]),  # bad at 100 and 200, good again at 300
            "c": ("rg", [1, 1, 1, 1]),
            "t": ("td", [0, 1, 1, 1]),
        }
    )
    cur = bad_share.curve(store, store.runs)
    rg = cur[cur["method"] == "rg"].set_index("step")
    assert rg["k"].tolist() == [0, 1, 2, 1]
    assert (rg["n"] == 3).all()
    assert rg.loc[200, "share"] == pytest.approx(2 / 3)
    lo, hi = bad_share.clopper_pearson(2, 3)
    assert (rg.loc[200, "lo"], rg.loc[200, "hi"]) == pytest.approx((lo, hi))
    td = cur[cur["method"] == "td"].set_index("step")
    assert td["k"].tolist() == [1, 0, 0, 0]


def test_a_diverged_run_is_bad_after_its_last_point() -> None:
    store = _store(
        {"a": ("rg", [1, 1, 1, 1]), "d": ("rg", [1, 1])},
        status={"d": "FAILED"},
    )
    rg = bad_share.curve(store, store.runs).set_index("step")
    assert rg["k"].tolist() == [0, 0, 1, 1]
    assert (rg["n"] == 2).all()


def test_paper_marks_come_from_the_claims() -> None:
    marks = {m.method: m for m in bad_share.paper_marks(claims.load(), 30000)}
    rate = next(c for c in claims.load() if c.id == "rg_bad_count_gridworld")
    assert (marks["rg"].k, marks["rg"].n) == (rate.paper["k"], rate.paper["n"])
    assert marks["td"].k == 0 and marks["td"].n == 80
    assert marks["rg"].step == 30000


def _reaches_probability(p: float, n: int, paper: float = 38 / 80) -> float:
    """P(the sensitivity rule says 'reaches the paper's share') when the true share is p."""
    total = 0.0
    for k in range(n + 1):
        lo, hi = bad_share.clopper_pearson(k, n)
        if lo <= paper <= hi and hi < bad_share.PAPER_SHARE_FAR:
            total += stats.binom.pmf(k, n, p)
    return total


def test_twenty_trials_tell_48_from_80_percent() -> None:
    """The preset's 20 trials: the rule finds a true 48 % share with >= 80 % probability and
    calls a true 80 % share 'the paper's' with at most 5 %."""
    assert _reaches_probability(38 / 80, 20) >= 0.80
    assert _reaches_probability(0.80, 20) <= 0.05
    assert _reaches_probability(38 / 80, 8) < 0.80  # the old quick count could not


def test_sentence_names_the_settings_that_reach_the_paper() -> None:
    mark = bad_share.Mark("rg", 38, 80, 30000)
    hit = bad_share.Setting("train.steps=30000", 9, 20, *bad_share.clopper_pearson(9, 20), True)
    miss = bad_share.Setting("the quick preset", 17, 20, *bad_share.clopper_pearson(17, 20), False)
    consistent = bad_share.sentence([hit, miss], mark).split(";")[0]
    assert "train.steps=30000" in consistent and "the quick preset" not in consistent
    assert bad_share.sentence([miss], mark).startswith("At none of the 1 settings")
    assert "make gridworld-sensitivity" in bad_share.sentence([], mark)


def test_sentence_says_on_which_side_of_the_paper_every_other_setting_lies() -> None:
    mark = bad_share.Mark("rg", 38, 80, 30000)

    def at(label: str, k: int, n: int) -> bad_share.Setting:
        lo, hi = bad_share.clopper_pearson(k, n)
        return bad_share.Setting(label, k, n, lo, hi, lo <= 38 / 80 <= hi and hi < 0.8)

    rows = [at("high", 17, 20), at("low", 0, 20), at("wide", 2, 3), at("paper", 9, 20)]
    line = bad_share.sentence(rows, mark)
    assert line == (
        "RG's bad share is consistent with the paper's 38/80 = 48% at: paper (9/20); "
        "above it at: high (17/20); below it at: low (0/20); "
        "too few trials to tell at: wide (2/3)."
    )
    assert bad_share.sentence(rows[:2], mark).startswith("At none of the 2 settings")


def test_every_sensitivity_setting_changes_one_thing_from_the_quick_preset() -> None:
    from tdrg import paper
    from tdrg.config import flatten

    base = flatten(paper.plan("gridworld_sensitivity", "quick", ["+sensitivity=base"]).cfg)
    folder = claims.CLAIMS_FILE.parent / "sensitivity"
    names = sorted(p.stem for p in folder.glob("*.yaml"))
    assert len(names) >= 6
    for name in names:
        cfg = flatten(paper.plan("gridworld_sensitivity", "quick", [f"+sensitivity={name}"]).cfg)
        changed = {k for k in base if base[k] != cfg.get(k)}
        assert len(changed) == (0 if name == "base" else 1), (name, changed)


def test_the_sensitivity_sweep_trains_every_setting_at_a_seed_before_the_next_seed() -> None:
    from hydra import compose, initialize_config_dir

    from tdrg.train import CONF_DIR

    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        d = compose("config", ["+experiment=gridworld_sensitivity"], return_hydra_config=True)
    assert list(d.hydra.sweeper.params) == ["seed", "+sensitivity"]  # the first is outermost


@pytest.mark.slow
def test_sensitivity_groups_stand_apart_from_the_paper_claims(tmp_path) -> None:
    from tdrg.report import groups, query

    from . import tiny_store

    uri = tiny_store.build(
        tmp_path,
        {
            "gridworld_sensitivity": [
                "experiment.trials.quick=2",
                "+sensitivity=base,lr_high",
            ]
        },
    )
    s = query.load(uri)
    assert len(s.runs) == 4
    gs = groups.groups(s)
    assert len(gs) == 2 and all(g.experiments == [] for g in gs)
    rows = bad_share.settings(s, gs, 38 / 80)
    assert sorted(r.label for r in rows) == ["the quick preset", "train.lr=0.0003"]
    assert all(r.n == 2 and 0 <= r.k <= 2 for r in rows)


def test_a_verdict_row_links_each_of_its_runs() -> None:
    import html as h

    from tdrg.report import html as page
    from tdrg.report.verdicts import Verdict

    c = next(c for c in claims.load() if c.id == "td_more_reward_gridworld")
    v = Verdict(c, "group label", "reproduced", "ours", "paper", group_key="k")
    runs = pd.DataFrame(
        {
            "run_id": ["a1", "b2"],
            "experiment_id": ["3", "3"],
            "tags.mlflow.runName": ["td-s0", "rg-s0"],
        }
    )
    row = page._row(v, h.escape, runs)
    assert "<summary>2 runs</summary>" in row
    link = "href='http://127.0.0.1:5000/#/experiments/3/runs/{}?workflowType=machine_learning'"
    assert link.format("a1") in row and link.format("b2") in row  # absolute, model training
    assert "<code class='rid'>a1</code>" in row  # the id to copy where no link may navigate
    served = page._row(v, h.escape, runs, "https://mlflow.lab:8443")
    assert "href='https://mlflow.lab:8443/#/experiments/3/runs/a1?" in served
    assert "<details>" not in page._row(v, h.escape, None)
