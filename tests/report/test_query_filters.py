"""The report's filters hold any value a tag can (tdrg/report/query.py `_filters`): a quote in
a --sweep id finds its runs; one that MLflow's filter language cannot hold is one line."""

from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient

from tdrg import tracking
from tdrg.report import query


def test_a_sweep_id_with_a_quote_finds_its_run(sqlite_uri: str, tmp_path) -> None:
    client = tracking.open_store(sqlite_uri)
    exp = tracking.experiment_id(client, "e", str(tmp_path / "art"))
    for sweep in ("x'y", "other"):
        run = client.create_run(exp, tags={tracking.TAG_SWEEP: sweep, tracking.TAG_COMMIT: "c"})
        MlflowClient(sqlite_uri).set_terminated(run.info.run_id)
    store = query.load(sqlite_uri, sweep="x'y")
    assert list(store.runs[f"tags.{tracking.TAG_SWEEP}"]) == ["x'y"]


def test_a_value_with_both_quotes_is_refused_in_one_line() -> None:
    with pytest.raises(query.ReportError, match=r"--sweep .*: a value with both ' and \" cannot"):
        query._filters(None, "a'b\"c", None, None)
