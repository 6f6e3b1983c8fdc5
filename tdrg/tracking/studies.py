"""Declared studies in the store: each plan is a run of experiment `tdrg-studies` (tagged
`tdrg.study`) holding `plan.json`, written before the study's runs (tdrg/report/study.py)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from tdrg.tracking import store_setup
from tdrg.tracking.names import STUDIES_EXPERIMENT, TAG_STUDY, sqlite_path
from tdrg.tracking.runs import experiment_tags

PLAN = "plan.json"
PLAN_PARAMS = ("scale", "seed_base", "code_version", "claims_sha256", "family")


def find(client: Any, name: str) -> Any | None:
    """The declared study `name` (its run), or None."""
    exp = client.get_experiment_by_name(STUDIES_EXPERIMENT)
    if exp is None:
        return None
    got = client.search_runs([exp.experiment_id], filter_string=f"tags.`{TAG_STUDY}` = '{name}'")
    return got[0] if got else None


def load(client: Any, name: str) -> dict[str, Any] | None:
    """The plan of study `name` as declared (None if there is none)."""
    run = find(client, name)
    if run is None:
        return None
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")  # no bar in a table
    with tempfile.TemporaryDirectory() as d:
        path = client.download_artifacts(run.info.run_id, PLAN, d)
        return json.loads(Path(path).read_text())


def location(client: Any) -> str | None:
    """Where the plans' artifacts go: beside a local sqlite store (its `artifacts/` folder), as
    for every tdrg experiment, never MLflow's default `./mlruns` under the current folder (a
    plan declared from another checkout would be lost with it); a server keeps its own."""
    db = sqlite_path(str(client.tracking_uri))
    if db is None:
        return None
    return (db.parent / store_setup.ARTIFACTS / STUDIES_EXPERIMENT).resolve().as_uri()


def write(client: Any, plan: dict[str, Any]) -> str:
    """Log `plan` as a FINISHED run of `tdrg-studies` named after its study; the run id."""
    name = plan["study"]
    exp = client.get_experiment_by_name(STUDIES_EXPERIMENT)
    exp_id = (
        exp.experiment_id
        if exp
        else client.create_experiment(
            STUDIES_EXPERIMENT, location(client), tags=experiment_tags(STUDIES_EXPERIMENT)
        )
    )
    rid = client.create_run(exp_id, run_name=name, tags={TAG_STUDY: name}).info.run_id
    for k in PLAN_PARAMS:
        client.log_param(rid, k, plan[k])
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / PLAN).write_text(json.dumps(plan, indent=1) + "\n")
        client.log_artifact(rid, str(Path(d) / PLAN))
    client.set_terminated(rid, "FINISHED")
    return rid
