"""A study outlives its store: the committed table stays the record, a new store's runs are
added to it, a rerun must reproduce its row exactly, and the merged study is judged as the
intact store would have judged it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from tdrg import catalog
from tdrg.report import export, merge, rejudge, results_figures, study, verdicts
from tdrg.report.query import ReportError
from tdrg.tracking import committed, open_store, studies
from tests.test_train_cli import TINY, cli

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"
QC2 = RESULTS / "qc-2"


def qc2() -> tuple[dict, pd.DataFrame, list[dict]]:
    return rejudge.read(QC2)


def test_the_table_split_in_two_merges_back_to_the_same_verdicts() -> None:
    plan, table, rows = qc2()
    gw = table["experiments"].fillna("") == "td_vs_rg_gridworld"
    lost = table[gw & (table["seed"].astype(int) >= 7007)]  # what a lost store held alone
    again = table[gw & (table["seed"].astype(int) == 7000)]  # trained again in the new store
    old = table.drop(index=lost.index)
    m = merge.merge(old, pd.concat([lost, again]))
    assert (m.kept, m.added, m.checked) == (len(old), len(lost), len(again))
    assert sorted(m.table["run_id"]) == sorted(table["run_id"])
    assert rejudge.compare(rows, rejudge.rejudge(plan, m.table)) == []


def test_a_table_with_two_finished_rows_of_one_key_is_refused() -> None:
    _, table, _ = qc2()
    twice = pd.concat([table, table.iloc[[3]]], ignore_index=True)
    with pytest.raises(ReportError, match=f"two FINISHED rows of run key {table['run_key'][3]}"):
        merge.merge(twice, table.iloc[0:0])


def test_a_rerun_that_differs_is_refused_and_names_what_differs() -> None:
    _, table, _ = qc2()
    again = table[table["name"] == table["name"].iloc[0]].copy()
    again["final_loss"] = again["final_loss"].astype(float) * (1 + 1e-12)
    with pytest.raises(ReportError, match=r"1 reruns differ .*: final_loss "):
        merge.merge(table, again)


def test_an_open_row_is_replaced_by_its_finished_run_and_labels_name_the_merged_seeds() -> None:
    _, table, _ = qc2()
    gw = table[table["experiments"].fillna("") == "td_vs_rg_gridworld"].copy()
    label = gw["group_label"].iloc[0]
    assert "seeds 7000-7013" in label
    old = gw[gw["seed"].astype(int) < 7010].copy()
    old["group_label"] = label.replace("seeds 7000-7013", "seeds 7000-7009")
    open_row = old.index[0]
    new = pd.concat([gw[gw["seed"].astype(int) >= 7010], gw.loc[[open_row]]])
    old.loc[open_row, ["status", "counted"]] = ["RUNNING", 0]
    m = merge.merge(old, new)
    assert m.added == len(new) and m.checked == 0
    assert m.table["status"].eq("FINISHED").all() and len(m.table) == len(gw)
    assert set(m.table["group_label"]) == {label}


def write_table(
    folder: Path, cells: list[tuple[str, int, str]], code: str = "c0", experiment: str = "x"
) -> None:
    """A runs.csv of `cells` (method, seed, status); a method `then:M` is a continuation of
    method M (a row with an init_run)."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = [
        {
            "status": st,
            "code_version": code,
            "method": m.removeprefix("then:"),
            "seed": s,
            "experiment": experiment,
            "init_run": "r0" if m.startswith("then:") else "",
        }
        for m, s, st in cells
    ]
    pd.DataFrame(rows).to_csv(folder / "runs.csv", index=False)


def test_remaining_cells_are_what_the_table_has_not_finished(tmp_path: Path) -> None:
    plan = {
        "experiments": [
            {"experiment": "x", "methods": ["td", "rg"], "trials": 4, "seeds": [10, 13]}
        ]
    }
    cells = [("td", 10, "FINISHED"), ("rg", 10, "FINISHED"), ("td", 11, "FINISHED")]
    cells += [("rg", 11, "KILLED"), ("td", 12, "FINISHED")]
    write_table(tmp_path, cells)
    done = committed.finished(tmp_path, "c0")
    assert done == {("x", "td"): {10: 1, 11: 1, 12: 1}, ("x", "rg"): {10: 1}}
    assert committed.remaining(plan, done) == [("x", "rg", [11, 12]), ("x", "td,rg", [13])]
    assert committed.finished(tmp_path, "other code") == {}  # another code's runs count for none
    assert committed.remaining(plan, {}) == [("x", "td,rg", [10, 11, 12, 13])]


def test_a_seed_whose_continuation_did_not_finish_is_trained_again(tmp_path: Path) -> None:
    """rg_then_td: each RG run is continued by TD; the seed is done only with both."""
    assert (catalog.jobs_per_trial("rg_then_td"), catalog.runs_per_trial("rg_then_td")) == (1, 2)
    assert (
        catalog.continuation("rg_then_td") == "td" and catalog.continuation("bsg_gridworld") == ""
    )
    plan = {"experiments": [{"experiment": "rg_then_td", "methods": ["rg"], "seeds": [10, 13]}]}
    cells = [("rg", 10, "FINISHED"), ("then:td", 10, "FINISHED"), ("rg", 11, "FINISHED")]
    cells += [("then:td", 11, "KILLED"), ("rg", 12, "FINISHED")]
    write_table(tmp_path, cells, experiment="rg_then_td")
    done = committed.finished(tmp_path, "c0")
    assert done == {("rg_then_td", "rg"): {10: 1, 11: 1, 12: 1}, ("rg_then_td", "then:td"): {10: 1}}
    assert committed.remaining(plan, done) == [("rg_then_td", "rg", [11, 12, 13])]


def test_a_plan_is_restored_once_and_another_plan_is_refused(tmp_path: Path) -> None:
    res = tmp_path / "res"
    res.mkdir()
    plan = json.loads(json.dumps(study.build_plan("gw1", "paper", ["td_vs_rg_gridworld"], 5000)))
    (res / "plan.json").write_text(json.dumps(plan, indent=1))
    client = open_store(f"sqlite:///{tmp_path}/new.db")
    line = committed.restore(client, res, "gw1")
    assert line.startswith("restored the plan of gw1 (declared ")
    assert studies.load(client, "gw1") == plan
    assert studies.find(client, "gw1").data.tags[committed.RESTORED_FROM].endswith("plan.json")
    assert committed.restore(client, res, "gw1") == ""  # the same plan: kept, not doubled
    other = open_store(f"sqlite:///{tmp_path}/other.db")
    studies.write(other, {**plan, "declared": "2026-01-01T00:00:00Z"})
    with pytest.raises(committed.CommittedError, match="is not .*plan.json"):
        committed.restore(other, res, "gw1")
    with pytest.raises(committed.CommittedError, match="is the plan of 'gw1'"):
        committed.restore(client, res, "gw2")
    fresh = tmp_path / "fresh"  # a study declared in the store, its folder not yet written
    assert committed.restore(client, fresh, "gw1").startswith("wrote the plan of gw1 to ")
    assert json.loads((fresh / "plan.json").read_text()) == plan
    with pytest.raises(committed.CommittedError, match="declare it first"):
        committed.restore(client, tmp_path / "none", "gw3")


def test_a_first_merge_before_any_run_is_one_line(tmp_path: Path, capsys) -> None:
    plan = json.loads(json.dumps(study.build_plan("gw1", "paper", ["td_vs_rg_gridworld"], 5000)))
    uri = f"sqlite:///{tmp_path}/s.db"
    studies.write(open_store(uri), plan)
    res = tmp_path / "res"
    assert committed.restore(open_store(uri), res, "gw1").startswith("wrote the plan")
    assert merge.main(["--uri", uri, "--study", "gw1", "--into", str(res)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == f"tdrg.report.merge: no runs of 'gw1' yet, in {uri} or in {res}"
    other = f"sqlite:///{tmp_path}/other.db"
    studies.write(open_store(other), {**plan, "declared": "2026-01-01T00:00:00Z"})
    assert merge.main(["--uri", other, "--study", "gw1", "--into", str(res)]) == 1
    assert "the store's plan of 'gw1' is not" in capsys.readouterr().err
    assert sorted(p.name for p in res.iterdir()) == ["plan.json"]  # nothing else written


def test_the_paper_command_trains_only_the_cells_the_table_lacks(tmp_path: Path, capsys) -> None:
    from tdrg import identity, paper

    res = tmp_path / "res"
    plan = json.loads(json.dumps(study.build_plan("gw1", "paper", ["td_vs_rg_gridworld"], 5000)))
    cells = [(m, s, "FINISHED") for s in range(5000, 5078) for m in ("td", "rg")]
    write_table(res, [*cells, ("td", 5078, "FINISHED")], identity.code_version())
    df = pd.read_csv(res / "runs.csv")
    df["experiment"] = "td_vs_rg_gridworld"
    df.to_csv(res / "runs.csv", index=False)
    (res / "plan.json").write_text(json.dumps(plan))
    uri = f"sqlite:///{tmp_path}/new.db"
    args = paper._parser().parse_args(
        ["--study", "gw1", "--results", str(res), f"tracking.uri={uri}"]
    )
    assert paper._study_args(args) == ""
    out = capsys.readouterr().out
    assert "restored the plan of gw1" in out and "holds 157 FINISHED runs" in out
    assert "3 (seed, method) cells left" in out
    p = paper.plan("td_vs_rg_gridworld", "paper", args.overrides)
    tails = [c[-2:] for c in paper._commands(p, args)]
    assert tails == [["method=rg", "seed=5078"], ["method=td,rg", "seed=5079"]]
    args.stack = True  # stacked: one job per run of consecutive seeds, no seed beyond them
    stacked = [[c[6], *c[-2:]] for c in paper._commands(p, args)]
    assert stacked == [
        ["trials=1", "method=rg", "seed=5078"],
        ["trials=1", "method=td,rg", "seed=5079"],
    ]
    args.remaining = [("td_vs_rg_gridworld", "td,rg", [3, 4, 5, 9])]
    stacked = [[c[6], *c[-2:]] for c in paper._commands(p, args)]
    assert stacked == [
        ["trials=3", "method=td,rg", "seed=3"],
        ["trials=1", "method=td,rg", "seed=9"],
    ]
    args = paper._parser().parse_args(["--results", str(res)])
    assert "name it with --study" in paper._study_args(args)


def test_a_finished_study_of_older_code_trains_nothing(tmp_path: Path, capsys) -> None:
    """Every cell FINISHED in the table: nothing to train, and no checkout of its code needed;
    one cell short: the command asks for that code."""
    from tdrg import paper

    res = tmp_path / "res"
    plan = json.loads(json.dumps(study.build_plan("gw1", "paper", ["td_vs_rg_gridworld"], 5000)))
    plan["code_version"], plan["commit"] = "0123456789abcdef", "abc1234"
    (res / "plan.json").parent.mkdir(parents=True)
    (res / "plan.json").write_text(json.dumps(plan))
    cells = [(m, s, "FINISHED") for s in range(5000, 5080) for m in ("td", "rg")]
    write_table(res, cells, "0123456789abcdef", "td_vs_rg_gridworld")
    argv = ["--study", "gw1", "--results", str(res), f"tracking.uri=sqlite:///{tmp_path}/new.db"]
    assert paper.main(argv) == 0
    assert "holds every run of study 'gw1' FINISHED (code 0123456789abcdef)" in (
        capsys.readouterr().out
    )
    write_table(res, cells[:-1], "0123456789abcdef", "td_vs_rg_gridworld")
    assert paper.main(argv) == 2
    assert "git worktree add DIR abc1234" in capsys.readouterr().err


@pytest.mark.slow
def test_a_lost_store_continues_from_its_committed_results(tmp_path: Path) -> None:
    """Store A holds a study's 4 runs; its export is the record. A is lost with the seed-1 rows
    never committed; store B, its plan restored from the record, trains seed 1 again: merged,
    the study is judged exactly as A judged it. B's rerun of seed 0 must equal its rows."""
    base = ["-m", "+experiment=td_vs_rg_gridworld", "experiment.study=gw1", *TINY]
    base += ["eval.every=0", "hydra/launcher=basic"]
    plan = json.loads(json.dumps(study.build_plan("gw1", "paper", ["td_vs_rg_gridworld"], 0)))
    a, b, res = tmp_path / "a", tmp_path / "b", tmp_path / "res"
    for d in (a, b):
        d.mkdir()
    studies.write(open_store(f"sqlite:///{a}/mlflow.db"), plan)
    out = cli(a, *base, "seed=0,1", f"tracking.uri=sqlite:///{a}/mlflow.db")
    assert out.returncode == 0, out.stderr[-2000:]
    assert (
        export.main(["--uri", f"sqlite:///{a}/mlflow.db", "--study", "gw1", "--out", str(res)]) == 0
    )
    _, full, _ = rejudge.read(res)
    assert len(full) == 4 and full["experiment"].eq("td_vs_rg_gridworld").all()
    full[full["seed"] == "0"].to_csv(res / "runs.csv", index=False)  # seed 1 never committed
    # toy runs match no preset: judged as the preset's, so that every claim has rows to compare
    full["experiments"] = "td_vs_rg_gridworld"
    intact = rejudge.rejudge(plan, full)
    assert len(intact) >= 10
    shutil.rmtree(a)

    uri = f"sqlite:///{b}/mlflow.db"
    assert committed.restore(open_store(uri), res, "gw1")
    out = cli(b, *base, "seed=1", f"tracking.uri={uri}")
    assert out.returncode == 0, out.stderr[-2000:]
    assert merge.main(["--uri", uri, "--study", "gw1", "--into", str(res)]) == 0
    _, m, _ = rejudge.read(res)
    assert sorted(m["seed"]) == ["0", "0", "1", "1"] and m["status"].eq("FINISHED").all()
    m["experiments"] = "td_vs_rg_gridworld"
    again = [verdicts.as_row(v) for v in rejudge.rejudge(plan, m)]
    assert rejudge.compare(again, intact) == []  # the merged study judged as the intact one
    assert rejudge.main([str(res)]) == 0
    drawn = tmp_path / "drawn"  # F4 from the runs the new store holds, outcomes from the table
    shutil.copytree(res, drawn)
    m.to_csv(drawn / "runs.csv", index=False)
    caps = dict(results_figures.draw(drawn, uri))
    assert (drawn / "td_vs_rg_gridworld_F4.png").stat().st_size > 10_000
    assert "Pair: seed 1 " in caps["td_vs_rg_gridworld_F4.png"]
    assert "2 of the table's 4 runs are in the store" in caps["td_vs_rg_gridworld_F4.png"]
    assert "td_vs_rg_gridworld_F4.png" not in dict(results_figures.draw(drawn))  # no store

    out = cli(b, *base, "seed=0", f"tracking.uri={uri}")  # a rerun of committed rows
    assert out.returncode == 0, out.stderr[-2000:]
    m2 = merge.merge_into(uri, "gw1", res)
    assert (m2.kept, m2.added, m2.checked) == (4, 0, 4)  # seed 1's rows: B's own
    t = pd.read_csv(res / "runs.csv", dtype=str)
    t.loc[t["seed"] == "0", "final_loss"] = "1.5"  # a table that no longer matches its code
    t.to_csv(res / "runs.csv", index=False)
    before = (res / "runs.csv").read_bytes()
    assert merge.main(["--uri", uri, "--study", "gw1", "--into", str(res)]) == 1
    assert (res / "runs.csv").read_bytes() == before
