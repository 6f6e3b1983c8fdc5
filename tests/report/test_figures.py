"""The report's figures on a tiny real store (the real CLI at toy sizes): the bootstrap band, the
A1 aggregate panel and the per-group comparison figures."""

from __future__ import annotations

import re

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from mlflow.tracking import MlflowClient

from tdrg.report import aggregate, figures, groups, query

from . import tiny_store

ENVS = {"td_vs_rg_gridworld": tiny_store.RUNS["td_vs_rg_gridworld"]}


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> query.Store:
    """Grid World TD vs RG, 2 seeds each, plus one FAILED RG run."""
    uri = tiny_store.build(tmp_path_factory.mktemp("fig-store"), ENVS)
    c = MlflowClient(uri)
    exp = c.get_experiment_by_name("tdrg-gridworld").experiment_id
    fin = query.load(uri, ["td_vs_rg_gridworld"]).runs.iloc[0]
    params = {k[7:]: v for k, v in fin.items() if k.startswith("params.") and isinstance(v, str)}
    rid = c.create_run(
        exp,
        run_name="gridworld-rg-diverged",
        tags={
            "tdrg.experiment": "td_vs_rg_gridworld",
            "tdrg.method": "rg",
            "tdrg.setting": "offline",
            "tdrg.scale": "quick",
            "tdrg.status_reason": "FloatingPointError: diverged",
        },
    ).info.run_id
    for k, v in params.items():
        c.log_param(rid, k, v)
    c.set_terminated(rid, "FAILED")
    return query.load(uri)


def exp_runs(store: query.Store) -> dict:
    counted, _ = groups.counted(store)
    fin = counted[counted["status"] == "FINISHED"]
    return {e: (r, "quick scale · test") for e, r in fin.groupby("tags.tdrg.experiment")}


def _runs(store, experiment):
    return store.runs[store.runs["tags.tdrg.experiment"] == experiment]


@pytest.mark.slow
def test_training_panel_draws_each_run_and_a_band_inside_the_runs_range(store):
    runs = _runs(store, "td_vs_rg_gridworld")
    runs = runs[runs["status"] == "FINISHED"]
    fig, ax = plt.subplots()
    figures.training_panel(ax, store, runs, "V_O", "V_O", log=False)
    for meth, r in figures._by_method(runs):
        steps, vals = figures.curves(store, r, "V_O")
        assert np.ptp(vals, axis=0).max() > 0  # the runs differ: the band has a width
        lines = [ln for ln in ax.lines if ln.get_color() == figures.color(meth)]
        assert len(lines) == len(r) + 1  # one thin line per run, one bold mean
        for v in vals:
            assert any(np.allclose(ln.get_ydata(), v) for ln in lines)
        bands = [
            p for p in ax.collections if np.allclose(p.get_facecolor()[0][:3], _rgb(meth), 1e-3)
        ]
        assert len(bands) == 1
        y = bands[0].get_paths()[0].vertices[:, 1]
        assert y.min() >= np.nanmin(vals) - 1e-9 and y.max() <= np.nanmax(vals) + 1e-9
    assert re.search(r"TD mean \(n=2\)", " ".join(t.get_text() for t in ax.legend_.texts))
    plt.close(fig)


def _rgb(meth):
    from matplotlib.colors import to_rgb

    return to_rgb(figures.color(meth))


@pytest.mark.slow
def test_env_return_ranges_from_the_runs_env_facts(store):
    g = _runs(store, "td_vs_rg_gridworld").iloc[0]
    assert figures.env_return_range(g) == pytest.approx((-1.99, 1.0))
    cart = pd.Series({"params.env.name": "cartpole", "params.eval.horizon": "0"})
    assert figures.env_return_range(cart) == pytest.approx((-5.0, 500.0))
    cart["params.eval.horizon"] = "200"  # the evaluation horizon bounds the return
    assert figures.env_return_range(cart) == pytest.approx((-5.0, 200.0))
    mc = pd.Series({"params.env.name": "mountaincar"})
    assert figures.env_return_range(mc) == pytest.approx((-1000.0, 1.0))
    with pytest.raises(ValueError, match="no return range"):
        figures.env_return_range(pd.Series({"params.env.name": "pong"}))


@pytest.mark.slow
def test_a1_numbers_match_an_independent_read_of_the_store(store, tmp_path):
    er = exp_runs(store)
    cap = figures.a1(store, er, tmp_path / "A1.png")
    assert (tmp_path / "A1.png").stat().st_size > 5000
    assert "Not run: td_vs_rg_cartpole, td_vs_rg_mountaincar, td_vs_rg_acrobot" in cap
    client = MlflowClient(store.uri)
    ranges = {"td_vs_rg_gridworld": (-1.99, 1.0)}
    per = {"td": [], "rg": []}
    for e, (lo, hi) in ranges.items():
        runs = er[e][0]
        for m in per:
            got = []
            for rid in runs.loc[runs["tags.tdrg.method"] == m, "run_id"]:
                h = sorted(client.get_metric_history(rid, "eval/reward"), key=lambda p: p.step)
                v = np.array([p.value for p in h])
                late = v[len(v) - len(v) // 2 :].mean()
                got.append((late - lo) / (hi - lo))
            per[m].append(got)
    td, rg = aggregate.score_matrix(per["td"]), aggregate.score_matrix(per["rg"])
    assert f"TD {aggregate.iqm(td):.3f} [" in cap
    assert f"RG {aggregate.iqm(rg):.3f} [" in cap
    assert f"P(TD > RG) = {aggregate.prob_improvement(td, rg):.3f} [" in cap
    assert "seed 20220101" in cap


def test_a1_with_no_env_run_is_a_not_run_panel(tmp_path):
    s = query.Store("sqlite:///none", pd.DataFrame())
    cap = figures.a1(s, {}, tmp_path / "A1.png")
    assert cap.startswith("Not run:") and "td_vs_rg_acrobot" in cap
    assert (tmp_path / "A1.png").stat().st_size > 3000


@pytest.mark.slow
def test_group_figures_write_the_files_and_count_every_run(store, tmp_path):
    runs = _runs(store, "td_vs_rg_gridworld")  # 4 FINISHED + 1 FAILED
    assert (runs["status"] == "FAILED").sum() == 1
    out = figures.group_figures(store, runs, tmp_path / "g")
    assert len(out) == 2
    for title, file, _ in out:
        assert title.startswith("gridworld · offline · γ 0.95")
        assert (tmp_path / "g" / file).stat().st_size > 5000
        assert "/" not in file
    assert "reward, loss, V_O, V_pT, V_T" in out[0][2]
    assert "5 runs (rg: 3, td: 2), 1 not finished" in out[0][2]
    assert out[1][2].startswith("Robustness curve and outcomes")
    oc = figures.outcome_counts(runs).set_index("method")
    fin = runs[runs["status"] == "FINISHED"]
    for m in ("td", "rg"):
        f = fin[fin["tags.tdrg.method"] == m]
        assert oc.at[m, "runs"] == (runs["tags.tdrg.method"] == m).sum()
        assert oc.at[m, "regime bad"] == (f["metrics.regime_bad"] == 1).sum()
        assert oc.at[m, "regime good"] + oc.at[m, "regime bad"] == len(f)
        assert oc.at[m, "policy succeeds"] + oc.at[m, "policy fails"] == len(f)
    assert oc.at["rg", "not finished"] == 1 and oc.at["td", "not finished"] == 0
    # the same runs give the same file names; other runs other names
    again = figures.group_figures(store, runs, tmp_path / "g")
    assert [f for _, f, _ in again] == [f for _, f, _ in out]
    fin_only = figures.group_figures(store, fin, tmp_path / "g", "gw")
    assert [f for _, f, _ in fin_only] == ["gw-training.png", "gw-final.png"]
    assert "4 runs (rg: 2, td: 2), 0 not finished" in fin_only[0][2]


@pytest.mark.slow
def test_group_figures_of_runs_without_histories_say_so(store, tmp_path):
    failed = store.runs[store.runs["status"] == "FAILED"]
    out = figures.group_figures(store, failed, tmp_path)
    assert "1 runs (rg: 1), 1 not finished" in out[0][2]
    assert "Robustness" not in out[1][2] and "policy succeeds 0 of 1 runs" in out[1][2]
    with pytest.raises(ValueError, match="at least one run"):
        figures.group_figures(store, failed.iloc[0:0], tmp_path)
    for _, file, _ in out:
        assert (tmp_path / file).stat().st_size > 3000


def test_f4_outcome_legend_gives_each_method_its_bar_colour() -> None:
    """Issue 34: the legend's "goal reached" swatch took RG's red while TD's bar was blue."""
    runs = pd.DataFrame({"run_id": ["a", "b", "c"], "tags.tdrg.method": ["rg", "td", "rg"]})
    q = pd.DataFrame({"run_id": ["a", "b", "c"], "goal_reached": [0.0, 1.0, 1.0]})
    fig, ax = plt.subplots()
    figures._f4_outcomes(ax, runs, q)
    legend = {
        t.get_text(): h.get_facecolor()
        for t, h in zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles, strict=True)
    }
    plt.close(fig)
    from matplotlib.colors import to_rgba

    assert legend["TD: goal reached"] == to_rgba(figures.color("td"))
    assert legend["RG: goal reached"] == to_rgba(figures.color("rg"))
    assert "bad policy" in legend
