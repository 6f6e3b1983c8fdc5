"""A study re-judged from its exported data alone (docs/results/NAME) gives the verdicts it
was exported with; a table that says otherwise is caught row by row."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd

from tdrg.report import rejudge

QC2 = Path(__file__).resolve().parents[2] / "docs" / "results" / "qc-2"


def test_the_committed_quick_study_rejudges_to_its_own_verdicts(capsys) -> None:
    assert rejudge.main([str(QC2)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{QC2}: study qc-2, 185 runs, 70 rows re-judged")
    assert "reproduced    central_thesis_gridworld  12/14 pairs show every event" in out
    assert out.rstrip().endswith("every row equals " + str(QC2 / "verdicts.json"))


def test_a_changed_table_is_caught_on_the_rows_it_changes(tmp_path: Path, capsys) -> None:
    d = tmp_path / "qc-2"
    shutil.copytree(QC2, d)
    t = pd.read_csv(d / "runs.csv", dtype=str)
    gw = t["experiments"].fillna("").str.contains("td_vs_rg_gridworld")
    rg = gw & (t["method"] == "rg")
    t.loc[rg, "goal_reached"] = "1.0"  # every RG run of the Grid World now reaches the goal
    t.to_csv(d / "runs.csv", index=False)
    assert rejudge.main([str(d)]) == 1
    out = capsys.readouterr().out
    assert "rows differ from" in out
    assert "\n  rg_bad_count_gridworld: inconclusive (12/14;" in out
    assert "\n  td_more_reward_gridworld:" not in out  # reward untouched: that row stands


def test_an_old_export_without_groups_is_one_line(tmp_path: Path, capsys) -> None:
    d = tmp_path / "old"
    shutil.copytree(QC2, d)
    t = pd.read_csv(d / "runs.csv", dtype=str).drop(columns=["group"])
    t.to_csv(d / "runs.csv", index=False)
    assert rejudge.main([str(d)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("tdrg.report.rejudge: ") and "export it again" in err
    assert "\n" not in err
