"""Which runs count: FINISHED and diverged ones, each run key once (the latest)."""

from __future__ import annotations

import pandas as pd

from tdrg.report import groups
from tdrg.report.query import Store


def test_a_rerun_counts_once_and_a_diverged_run_counts() -> None:
    runs = pd.DataFrame(
        {
            "run_id": ["old", "new", "other", "killed", "untagged", "div", "broken"],
            "status": [
                "FINISHED",
                "FINISHED",
                "FINISHED",
                "KILLED",
                "FINISHED",
                "FAILED",
                "FAILED",
            ],
            "start_time": pd.to_datetime([2, 5, 1, 9, 3, 4, 6], unit="s"),
            "tags.tdrg.run_key": ["k1", "k1", "k2", "k1", None, "k3", "k4"],
            "tags.tdrg.status_reason": [None] * 5
            + ["DivergedError: loss is nan at step 9", "OSError: disk full"],
        }
    )
    counted, other = groups.counted(Store("sqlite:///unused.db", runs))
    assert sorted(counted["run_id"]) == ["div", "new", "other", "untagged"]
    assert sorted(other["run_id"]) == ["broken", "killed", "old"]
