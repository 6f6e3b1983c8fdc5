"""`make ui`'s experiment tags: each experiment kind its own description and view, and a
description a user edited never written over (a real sqlite store, no server)."""

from __future__ import annotations

from pathlib import Path

from mlflow.tracking import MlflowClient

from tdrg.report import ui
from tdrg.tracking import runs, view
from tdrg.tracking.names import REPORT_EXPERIMENT, STUDIES_EXPERIMENT, TAG_NOTE, TAG_VIEW


def test_each_kind_has_its_description_and_an_edit_survives_make_ui(tmp_path: Path) -> None:
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    client = MlflowClient(uri)
    root = str(tmp_path / "artifacts")
    train = runs.experiment_id(client, "tdrg-gridworld", root)
    report = runs.experiment_id(client, REPORT_EXPERIMENT, root)
    legacy = client.create_experiment(STUDIES_EXPERIMENT)
    client.set_experiment_tag(legacy, TAG_NOTE, view.description("studies"))  # an old store's
    ui.links(uri, "http://127.0.0.1:5000")
    tags = {e: client.get_experiment(e).tags for e in (train, report, legacy)}
    assert tags[train][TAG_NOTE] == view.description("gridworld")
    assert tags[report][TAG_NOTE] == view.REPORT_DESCRIPTION
    assert not any(k.startswith(TAG_VIEW) for k in tags[report])  # no training comparison view
    assert tags[legacy][TAG_NOTE] == view.STUDIES_DESCRIPTION  # tdrg's old text replaced
    client.set_experiment_tag(train, TAG_NOTE, "my notes on this sweep")
    ui.links(uri, "http://127.0.0.1:5000")  # `make ui` again
    assert client.get_experiment(train).tags[TAG_NOTE] == "my notes on this sweep"
