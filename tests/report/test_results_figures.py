"""A study's figures from its committed table alone: the greedy outcome read from the reward
where the rewards tell it, the bad share counted as the report counts it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd

from tdrg.envs.gridworld import GridWorld
from tdrg.report import bad_share, rejudge, results_figures

GW = Path(__file__).resolve().parents[2] / "docs" / "results" / "gw-paper-1"


def test_a_grid_world_rollout_reaches_the_goal_exactly_when_its_reward_is_positive() -> None:
    env = GridWorld()
    h = env.horizon
    shortest_goal_is_worst = env.goal_reward + (h - 1) * env.step_reward  # goal on the last move
    best_miss = max(h * env.step_reward, env.trap_reward)  # time out, or a trap at once
    assert shortest_goal_is_worst > 0 >= best_miss
    _, table, _ = rejudge.read(GW)  # and on the runs: final reward > 0 iff the goal was reached
    done = table[table["status"] == "FINISHED"]
    assert len(done) >= 100
    assert ((done["final_reward"] > 0) == (done["goal_reached"] == 1)).all()
    assert results_figures.outcome_from_reward("td_vs_rg_gridworld", "paper")
    assert not results_figures.outcome_from_reward("td_vs_rg_cartpole", "quick")
    assert not results_figures.outcome_from_reward("gridworld_slip", "quick")


def simulated(folder: Path) -> None:
    """gw-paper-1's plan over 3 RG and 2 TD runs whose outcomes at each step are known."""
    folder.mkdir()
    shutil.copy(GW / "plan.json", folder / "plan.json")
    (folder / "verdicts.json").write_text("[]")
    histories = {
        ("rg", 1): "0:-1 500:0.95 1000:-1",
        ("rg", 2): "0:-1 500:0.95 1000:0.95",
        ("rg", 3): "0:-1 500:-1 1000:-1",
        ("td", 1): "0:-1 500:0.95 1000:0.95",
        ("td", 2): "0:-1 500:0.83 1000:0.95",
    }
    rows = [
        {
            "run_id": f"{m}{s}",
            "name": f"{m}-s{s}",
            "status": "FINISHED",
            "seed": str(s),
            "method": m,
            "group": "g",
            "group_label": "g",
            "experiments": "td_vs_rg_gridworld",
            "counted": 1,
            "eval_reward": h,
        }
        for (m, s), h in histories.items()
    ]
    rows.append({**rows[0], "run_id": "left-out", "counted": 0, "eval_reward": "0:-1 1000:-1"})
    pd.DataFrame(rows).to_csv(folder / "runs.csv", index=False)


def test_the_bad_share_counts_each_step_of_the_simulated_runs(tmp_path: Path) -> None:
    simulated(tmp_path / "s")
    _, table, _ = rejudge.read(tmp_path / "s")
    store, runs = results_figures.table_store(table, with_outcome=True)
    assert len(runs) == 5  # the left-out run is not drawn
    cur = bad_share.curve(store, runs).set_index(["method", "step"])
    assert [tuple(cur.loc[("rg", s), ["k", "n"]]) for s in (0, 500, 1000)] == [
        (3, 3),
        (1, 3),
        (2, 3),
    ]
    assert [tuple(cur.loc[("td", s), ["k", "n"]]) for s in (0, 500, 1000)] == [
        (2, 2),
        (0, 2),
        (0, 2),
    ]
    drawn = results_figures.draw(tmp_path / "s")
    assert [n for n, _ in drawn] == [
        "td_vs_rg_gridworld_reward.png",
        "td_vs_rg_gridworld_bad_share.png",
    ]
    assert "rg 2/3 bad at step 1000" in drawn[1][1] and "td 0/2 bad at step 1000" in drawn[1][1]
    assert all((tmp_path / "s" / n).stat().st_size > 10_000 for n, _ in drawn)
    al = results_figures.alphas("td_vs_rg_gridworld", "paper")
    assert al[0] == 0 and len(al) == 12  # eval.alphas of the preset; robust_at_<j> for j >= 1
    t = pd.read_csv(tmp_path / "s" / "runs.csv")
    for j in range(1, len(al)):
        t[f"robust_at_{j}"] = 0.95 - j / 10
    t.to_csv(tmp_path / "s" / "runs.csv", index=False)
    drawn = dict(results_figures.draw(tmp_path / "s"))
    assert "11 scales from 0.0001 to 1" in drawn["td_vs_rg_gridworld_robustness.png"]


def test_a_table_with_no_counted_runs_is_one_line(tmp_path: Path, capsys) -> None:
    simulated(tmp_path / "s")
    t = pd.read_csv(tmp_path / "s" / "runs.csv")
    t["counted"] = 0
    t.to_csv(tmp_path / "s" / "runs.csv", index=False)
    assert results_figures.main([str(tmp_path / "s")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tdrg.report.results_figures: ") and "no counted runs" in err
    assert json.loads((tmp_path / "s" / "verdicts.json").read_text()) == []


def test_with_a_store_each_presets_paper_figure_is_drawn_over_the_runs_it_holds(
    tmp_path: Path,
) -> None:
    """A study of gridworld_gamma085 (one TD/RG pair) and bsg_gridworld (one run), trained into
    a real store and exported: with the store, F5 and F11 are the report's figures over the
    table's runs it holds; without it, neither."""
    from tdrg.report import export, study
    from tdrg.tracking import open_store, studies
    from tests.test_train_cli import TINY, cli

    names = ["gridworld_gamma085", "bsg_gridworld"]
    plan = json.loads(json.dumps(study.build_plan("sf", "paper", names, 0)))
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    studies.write(open_store(uri), plan)
    for e in names:
        args = ["-m", f"+experiment={e}", "experiment.study=sf", "seed=0", *TINY, "eval.every=10"]
        out = cli(tmp_path, *args, "hydra/launcher=basic", f"tracking.uri={uri}")
        assert out.returncode == 0, out.stderr[-2000:]
    res = tmp_path / "res"
    assert export.main(["--uri", uri, "--study", "sf", "--out", str(res)]) == 0
    _, table, _ = rejudge.read(res)
    table["experiments"] = table["experiment"]  # toy runs match no preset: judged as theirs
    table["counted"] = 1
    table.to_csv(res / "runs.csv", index=False)
    caps = dict(results_figures.draw(res, uri))
    assert (res / "gridworld_gamma085_F5.png").stat().st_size > 10_000
    assert "2 runs (rg: 1, td: 1 trials)" in caps["gridworld_gamma085_F5.png"]
    assert "2 of the table's 2 runs are in the store" in caps["gridworld_gamma085_F5.png"]
    assert "1 of the table's 1 runs are in the store" in caps["bsg_gridworld_F11.png"]
    assert not {"gridworld_gamma085_F5.png", "bsg_gridworld_F11.png"} & set(
        dict(results_figures.draw(res))
    )
