"""A job's runs found again on a rerun: a group killed while its members were being finished
goes on in the same runs, with no run beside them and no point logged twice."""

from __future__ import annotations

from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tdrg.run import job
from tests.test_mlflow_contract import config


def histories(client: MlflowClient, run_id: str) -> dict[str, list[tuple[int, float]]]:
    keys = [k for k in client.get_run(run_id).data.metrics if not k.startswith("system/")]
    return {
        k: sorted((m.step, m.value) for m in client.get_metric_history(run_id, k)) for k in keys
    }


@pytest.mark.slow
def test_a_group_killed_while_finishing_reruns_into_its_own_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    cfg = config(tmp_path, "env=gridworld", "trials=3")
    first = job.run(cfg, None, progress=False)
    client = MlflowClient(cfg.tracking.uri)
    ids = [s["run_id"] for s in first]
    before = {r: histories(client, r) for r in ids}
    client.update_run(ids[2], status="KILLED")  # the kill came while member 3 was finishing
    again = job.run(cfg, None, progress=False)
    assert [s["run_id"] for s in again] == ids
    runs = client.search_runs([client.get_run(ids[0]).info.experiment_id])
    assert sorted(r.info.run_id for r in runs) == sorted(ids)
    assert {r.info.status for r in runs} == {"FINISHED"}
    assert {r: histories(client, r) for r in ids} == before
