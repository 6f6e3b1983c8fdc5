"""A run's trained net as an MLflow 3 logged model: the experiment's Models tab lists it, its
run's final metrics are linked to it, `runs:/<run>/model` and `models:/<id>` load it, and
`python -m tdrg.register RUN` puts it in the model registry."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tdrg.tracking.names import METRIC_BATCH

MODEL_NAME = "model"
"""The logged model's name: MLflow resolves `runs:/<run>/model` to the run's model of this
name (its RunsArtifactRepository), so `init.from_run` and `mlflow.pytorch.load_model` find it."""
MODEL_TYPE = "tdrg Q-network"


def find(client: Any, experiment_id: str, run_id: str) -> Any | None:
    """The run's logged model (the newest, if a replay or a resume made more than one)."""
    found = client.search_logged_models(
        experiment_ids=[experiment_id],
        filter_string=f"source_run_id = '{run_id}' AND name = '{MODEL_NAME}'",
        order_by=[{"field_name": "creation_timestamp", "ascending": False}],
    )
    return found[0] if found else None


def log(
    client: Any,
    run_id: str,
    experiment_id: str,
    local_dir: Path,
    step: int,
    params: dict[str, str],
    tags: dict[str, str],
) -> str:
    """Create the run's logged model from a saved MLflow model folder, as its output at `step`;
    the model's id. Idempotent: a READY model of the run is kept (a replay sent it before)."""
    from mlflow.entities import LoggedModelOutput, LoggedModelStatus

    model = find(client, experiment_id, run_id)
    if model is not None and model.status == LoggedModelStatus.READY:
        return str(model.model_id)
    if model is None:
        model = client.create_logged_model(
            experiment_id,
            name=MODEL_NAME,
            source_run_id=run_id,
            params=params,
            tags=tags,
            model_type=MODEL_TYPE,
        )
    client.log_model_artifacts(model.model_id, str(local_dir))
    client.log_outputs(run_id, [LoggedModelOutput(model.model_id, step)])
    client.finalize_logged_model(model.model_id, LoggedModelStatus.READY)
    return str(model.model_id)


def link_metrics(client: Any, run_id: str, model_id: str, metrics: list[Any]) -> None:
    """Log MLflow `Metric`s of the run again with `model_id`: the store keeps the run's points
    once (an identical point is not added twice) and links them to the model."""
    from mlflow.entities import Metric

    linked = [Metric(m.key, m.value, m.timestamp, m.step, model_id=model_id) for m in metrics]
    for i in range(0, len(linked), METRIC_BATCH):
        client.log_batch(run_id, metrics=linked[i : i + METRIC_BATCH])
