"""A copied store opens every artifact and rebuilds the report (store_setup.rehome)."""

from __future__ import annotations

import shutil
from pathlib import Path

import mlflow
from mlflow.tracking import MlflowClient

from tdrg.report.__main__ import main as report
from tdrg.run.job import run
from tdrg.tracking import store_setup
from tests.test_mlflow_contract import config, walk


def test_a_copied_store_opens_every_artifact_and_rebuilds_the_report(tmp_path: Path) -> None:
    for method in ("td", "rg"):
        run(config(tmp_path / "a", f"method={method}"))
    shutil.copytree(tmp_path / "a" / "mlruns", tmp_path / "b" / "mlruns")
    shutil.rmtree(tmp_path / "a")  # the original is gone: only the copy's files can answer
    uri = f"sqlite:///{tmp_path}/b/mlruns/mlflow.db"
    out = tmp_path / "report"
    assert report(["--uri", uri, "--out", str(out)]) == 0  # opens the store: re-homes it
    client = MlflowClient(uri)
    runs = client.search_runs([e.experiment_id for e in client.search_experiments()])
    assert len(runs) == 3  # two training runs and the report's
    for r in runs:
        assert r.info.artifact_uri.startswith((tmp_path / "b").as_uri())
        files = walk(client, r.info.run_id)
        assert files
        for f in files:
            assert Path(client.download_artifacts(r.info.run_id, f, str(tmp_path / "dl"))).is_file()
    mlflow.set_tracking_uri(uri)
    trained = [r for r in runs if r.data.tags.get("mlflow.runName", "").startswith(("td", "rg"))]
    assert len(trained) == 2
    mlflow.pytorch.load_model(f"runs:/{trained[0].info.run_id}/model")
    assert "data:image/png;base64," in (out / "index.html").read_text()


def test_artifacts_go_beside_the_store_whatever_the_working_folder(
    tmp_path: Path, monkeypatch
) -> None:
    """The default artifact root is the store's folder, not the cwd's mlruns/."""
    cwd, store = tmp_path / "checkout", tmp_path / "elsewhere"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    cfg = config(tmp_path, f"tracking.uri=sqlite:///{store}/h.db", "tracking.artifact_root=")
    run(cfg)
    client = MlflowClient(f"sqlite:///{store}/h.db")
    (r,) = client.search_runs([e.experiment_id for e in client.search_experiments()])
    assert r.info.artifact_uri.startswith((store / "artifacts").as_uri())
    assert walk(client, r.info.run_id)
    assert not (cwd / "mlruns").exists()
    assert store_setup.rehome(store / "h.db") == []  # nothing moved: the run-key lease neither


def test_a_copy_writes_new_runs_into_its_own_folder(tmp_path: Path) -> None:
    """The original stays; the copy's new run lands in the copy, and the copy keeps reading
    every run once the original is removed."""
    run(config(tmp_path / "a", "method=td", "tracking.artifact_root="))
    shutil.copytree(tmp_path / "a" / "mlruns", tmp_path / "b" / "mlruns")
    run(config(tmp_path / "b", "method=rg", "tracking.artifact_root="))
    shutil.rmtree(tmp_path / "a")
    uri = f"sqlite:///{tmp_path}/b/mlruns/mlflow.db"
    client = MlflowClient(uri)
    runs = client.search_runs([e.experiment_id for e in client.search_experiments()])
    assert len(runs) == 2
    for r in runs:
        assert r.info.artifact_uri.startswith((tmp_path / "b").as_uri()), r.info.artifact_uri
        for f in walk(client, r.info.run_id):
            assert Path(client.download_artifacts(r.info.run_id, f, str(tmp_path / "dl"))).is_file()
