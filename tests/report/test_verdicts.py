"""Which runs the verdicts count: FINISHED ones, each run key once (the latest)."""

from __future__ import annotations

import pandas as pd

from tdrg.report import verdicts
from tdrg.report.query import Store


def test_a_rerun_of_the_same_key_counts_once_as_the_latest() -> None:
    runs = pd.DataFrame(
        {
            "run_id": ["old", "new", "other", "killed", "untagged"],
            "status": ["FINISHED", "FINISHED", "FINISHED", "KILLED", "FINISHED"],
            "start_time": pd.to_datetime([2, 5, 1, 9, 3], unit="s"),
            "tags.tdrg.run_key": ["k1", "k1", "k2", "k1", None],
        }
    )
    store = Store("sqlite:///unused.db", runs)
    assert sorted(verdicts.finished(store)["run_id"]) == ["new", "other", "untagged"]
    fin = runs[runs["status"] == "FINISHED"]
    assert list(verdicts.superseded(fin)["run_id"]) == ["old"]


def test_runs_from_before_run_keys_all_count() -> None:
    runs = pd.DataFrame(
        {
            "run_id": ["a", "b"],
            "status": ["FINISHED", "FINISHED"],
            "start_time": pd.to_datetime([1, 2], unit="s"),
        }
    )
    assert sorted(verdicts.finished(Store("sqlite:///unused.db", runs))["run_id"]) == ["a", "b"]
