"""Each training run's net is an MLflow logged model (tdrg/tracking/models.py): listed by the
experiment, linked to its run as an output, carrying the run's final metrics; loaded by
`runs:/<run>/model` and `models:/<id>`; registered only on demand (tdrg/register.py)."""

from __future__ import annotations

from pathlib import Path

import mlflow
import pytest
import torch
from mlflow.entities import LoggedModelStatus
from mlflow.tracking import MlflowClient

from tdrg.register import NotRegistered, register
from tdrg.run.job import run
from tdrg.tracking import models
from tests.test_mlflow_contract import config, walk


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("models")
    cfg = config(tmp, "method=rg")
    (result,) = run(cfg)
    return cfg, MlflowClient(cfg.tracking.uri), result["run_id"]


def test_a_run_logs_one_ready_model_with_its_final_metrics(trained) -> None:
    cfg, client, run_id = trained
    r = client.get_run(run_id)
    (m,) = client.search_logged_models([r.info.experiment_id])
    assert (m.name, m.source_run_id, m.status) == ("model", run_id, LoggedModelStatus.READY)
    assert [o.model_id for o in r.outputs.model_outputs] == [m.model_id]
    assert r.outputs.model_outputs[0].step == cfg.train.steps
    linked = {x.key: x.value for x in m.metrics}
    assert linked["final/loss"] == r.data.metrics["final/loss"]
    assert linked["final/reward"] == r.data.metrics["final/reward"]
    assert m.params["method"] == "rg" and m.params["env"] == "gridworld"
    assert m.tags["tdrg.code_version"] == r.data.tags["tdrg.code_version"]
    assert not any(f.startswith("model/") for f in walk(client, run_id))  # stored once
    assert Path(m.artifact_location.removeprefix("file://"), "MLmodel").is_file()


def test_the_model_loads_by_run_and_by_id_with_the_same_weights(trained) -> None:
    cfg, client, run_id = trained
    mlflow.set_tracking_uri(cfg.tracking.uri)
    (m,) = client.search_logged_models([client.get_run(run_id).info.experiment_id])
    a = mlflow.pytorch.load_model(f"runs:/{run_id}/model").state_dict()
    b = mlflow.pytorch.load_model(f"models:/{m.model_id}").state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_logging_again_keeps_the_one_model(trained, tmp_path: Path) -> None:
    """A replay or a re-finished run logs the model again: the READY one is kept."""
    _, client, run_id = trained
    exp = client.get_run(run_id).info.experiment_id
    (m,) = client.search_logged_models([exp])
    (tmp_path / "MLmodel").write_text("not sent: the model is READY")
    assert models.log(client, run_id, exp, tmp_path, 1, {}, {}) == m.model_id
    assert len(client.search_logged_models([exp])) == 1


def test_register_on_demand_adds_a_version_each_time(trained) -> None:
    _, client, run_id = trained
    assert client.search_registered_models() == []  # training registers nothing
    name = client.get_run(run_id).info.run_name
    assert register(client, name)[:2] == ("tdrg-gridworld-rg", "1")
    assert register(client, run_id)[:2] == ("tdrg-gridworld-rg", "2")
    assert register(client, f"runs:/{run_id}", "mine")[:2] == ("mine", "1")
    mv = client.get_model_version("tdrg-gridworld-rg", "2")
    assert mv.run_id == run_id and mv.source.startswith("models:/m-")
    with pytest.raises(NotRegistered, match="no run 'nosuch'"):
        register(client, "nosuch")
