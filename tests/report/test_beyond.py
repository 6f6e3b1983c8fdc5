"""The "Beyond the paper" experiments: presets that compose, a section drawn from real runs,
the Baird claims judged by the paper's rules."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from tdrg.catalog import BEYOND_EXPERIMENTS
from tdrg.config import register
from tdrg.report import beyond_figures
from tdrg.report.__main__ import main as report_main
from tdrg.report.query import Store
from tdrg.tracking.names import TAG_COMMIT, TAG_EXPERIMENT, column
from tests.test_experiments import composed
from tests.test_train_cli import cli

register()


@pytest.mark.parametrize("name", BEYOND_EXPERIMENTS)
@pytest.mark.parametrize("scale", ["quick", "paper"])
def test_every_beyond_preset_composes_and_stacks_its_trials(name: str, scale: str) -> None:
    cfg, params = composed(name, scale)
    assert cfg.experiment.name == name
    assert cfg.trials == cfg.experiment.trials[scale]  # one job per config: all seeds stacked
    assert params["seed"] == f"range(0,{cfg.trials},{cfg.trials})"
    if name.startswith("baird"):
        assert cfg.env.name == "baird" and cfg.gamma == 0.99 and cfg.train.optimizer == "sgd"
        assert cfg.model.name == ("mlp" if name == "baird_mlp" else "linear")


def test_target_network_sweeps_c_on_both_envs_and_keeps_the_paper_at_paper_scale() -> None:
    """Quick's 3000 steps refresh a C = 100 target 30 times; C = 1000 waits for paper's 30000."""
    _, params = composed("target_network", "quick")
    assert params["env"] == "gridworld,cartpole" and params["method.target_period"] == "0,10,100"
    paper, paper_params = composed("target_network", "paper")
    assert list(paper.train.hidden) == [512, 1024, 1024] and paper.train.steps == 30000
    assert paper_params["method.target_period"] == "0,100,1000"


def test_baird_target_sweeps_c_and_its_c100_preset_is_one_point_of_that_sweep() -> None:
    cfg, params = composed("baird_target", "quick")
    assert params["method.target_period"] == "10,100,300,1000" and params["method"] == "td"
    assert cfg.method.target_period == 10 and cfg.train.steps == 10000
    c100, c100_params = composed("baird_target_c100", "quick")
    assert c100.method.target_period == 100 and c100_params["method.target_period"] == "100"


def runs_frame(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows)


def test_experiment_runs_keeps_the_latest_code_version_and_finished_runs() -> None:
    tag, commit = column(TAG_EXPERIMENT), column(TAG_COMMIT)
    runs = runs_frame(
        [
            {"run_id": "a", "status": "FINISHED", tag: "baird", commit: "old", "start_time": 1},
            {"run_id": "b", "status": "FINISHED", tag: "baird", commit: "new", "start_time": 2},
            {"run_id": "c", "status": "KILLED", tag: "baird", commit: "new", "start_time": 3},
            {"run_id": "d", "status": "FINISHED", tag: "other", commit: "new", "start_time": 4},
        ]
    )
    got = beyond_figures.experiment_runs(Store("x", runs), "baird")
    assert got["run_id"].tolist() == ["b"]


def test_a_swept_presets_runs_are_those_at_its_own_setting() -> None:
    """gridworld_slip sweeps p over 0.1, 0.2, 0.3 in runs tagged gridworld_slip: each preset's
    panel (B4) gets the runs at its own p, and a preset outside any sweep its tagged runs."""
    tag, commit = column(TAG_EXPERIMENT), column(TAG_COMMIT)
    rows = [
        {"run_id": f"r{p}", "status": "FINISHED", tag: "gridworld_slip", commit: "c"}
        | {"params.env.slip": p, "start_time": i}
        for i, p in enumerate(["0.1", "0.2", "0.3"])
    ]
    rows.append({"run_id": "b", "status": "FINISHED", tag: "baird", commit: "c", "start_time": 9})
    store = Store("x", runs_frame(rows))
    assert beyond_figures.preset_runs(store, "gridworld_slip")["run_id"].tolist() == ["r0.1"]
    assert beyond_figures.preset_runs(store, "gridworld_slip_p03")["run_id"].tolist() == ["r0.3"]
    assert beyond_figures.preset_runs(store, "baird")["run_id"].tolist() == ["b"]


def test_target_table_counts_per_env_method_and_period() -> None:
    runs = runs_frame(
        [
            {
                "params.env.name": "gridworld",
                "params.method.name": m,
                "params.method.target_period": str(c),
                "metrics.final_loss": loss,
                "metrics.final_reward": rew,
                "metrics.regime_bad": bad,
                "metrics.goal_reached": 1.0 - bad,
            }
            for m, c, loss, rew, bad in [
                ("td", 0, 1e-4, 0.9, 0.0),
                ("td", 0, 1e-6, 0.7, 1.0),
                ("td", 100, 1e-3, 0.9, 0.0),
                ("rg", 0, 1e-8, -1.0, 1.0),
            ]
        ]
    )
    t = beyond_figures.target_table(runs)
    assert t[["method", "C", "runs"]].values.tolist() == [
        ["rg", 0, 1],
        ["td", 0, 2],
        ["td", 100, 1],
    ]
    td0 = t[(t["method"] == "td") & (t["C"] == 0)].iloc[0]
    assert td0["final loss (geo. mean)"] == pytest.approx(1e-5)
    assert td0["final reward (mean)"] == pytest.approx(0.8)
    assert td0["bad regime"] == "1/2" and td0["goal reached"] == "1/2"


@pytest.mark.slow
def test_baird_preset_is_judged_and_drawn(tmp_path: Path) -> None:
    """The real preset (10 trials each: trials are not part of a group's config) trains, and
    the report judges its trend claims with the paper's rules and draws B1. 10, not 5: the
    sign test's smallest p at n = 5 is 1/32, which Holm over the report's family of tests
    leaves above 0.05."""
    r = cli(
        tmp_path, "-m", "+experiment=baird", "experiment.trials.quick=10", "train.progress=false"
    )
    assert r.returncode == 0, r.stderr[-3000:]
    uri = f"sqlite:///{tmp_path}/mlruns/mlflow.db"
    assert report_main(["--uri", uri, "--out", str(tmp_path / "rep"), "--no-mlflow"]) == 0
    rows = {v["claim"]: v for v in json.loads((tmp_path / "rep" / "verdicts.json").read_text())}
    assert rows["baird_td_loss_grows"]["verdict"] == "reproduced"
    assert rows["baird_rg_loss_falls"]["verdict"] == "reproduced"
    # an all-or-none claim needs 14 runs to reproduce: at 10 it is undecided, never contradicted
    assert rows["baird_td_weights_grow"]["verdict"] == "inconclusive"
    assert rows["baird_rg_weights_bounded"]["verdict"] == "inconclusive"
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "<h2 id='beyond'>Beyond the paper</h2>" in page and "alt='B1'" in page
    assert (tmp_path / "rep" / "B1.png").stat().st_size > 10_000


@pytest.mark.slow
def test_gradient_td_and_emphatic_presets_are_judged_and_drawn(tmp_path: Path) -> None:
    """Both presets train (16 seeded inits each, the book's 1000 sweeps), every one of their
    claims gets a verdict, and B5 is drawn. Expected emphatic TD's key matrix is positive
    definite for any features (Sutton, Mahmood & White 2016), so from every init its value
    error falls: 16 of 16 meet the claim, never contradicted (16/16 is p = 0.028 alone, which
    Holm over the page's tests may leave inconclusive)."""
    for name in ("baird_gradient_td", "baird_emphatic"):
        r = cli(tmp_path, "-m", f"+experiment={name}", "train.progress=false")
        assert r.returncode == 0, r.stderr[-3000:]
    uri = f"sqlite:///{tmp_path}/mlruns/mlflow.db"
    assert report_main(["--uri", uri, "--out", str(tmp_path / "rep"), "--no-mlflow"]) == 0
    rows = {v["claim"]: v for v in json.loads((tmp_path / "rep" / "verdicts.json").read_text())}
    for claim in ("baird_tdc_pbe_falls", "baird_tdc_ve_stays", "baird_gtd2_pbe_falls"):
        assert rows[claim]["verdict"] in ("reproduced", "contradicted", "inconclusive")
    etd = rows["baird_etd_converges"]
    assert etd["verdict"] in ("reproduced", "inconclusive") and "16/16 meet it" in etd["ours"]
    page = (tmp_path / "rep" / "index.html").read_text()
    assert "alt='B5'" in page and (tmp_path / "rep" / "B5.png").stat().st_size > 10_000
