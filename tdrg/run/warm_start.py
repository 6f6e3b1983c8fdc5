"""Start a run from another run's trained model (`init.from_run`): the paper's RG → TD."""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from tdrg.config import ConfigError
from tdrg.tracking import models as logged_models
from tdrg.training.qnet import load_weights, state_fingerprint

MODEL_DIR = logged_models.MODEL_NAME
"""A run's MLflow pytorch model (`runs:/<id>/model`; older runs' artifact folder of it)."""
STATE_FILE = "state_dict.pt"
"""Where runs logged before the MLflow model keep their weights (in `model/`)."""


@dataclass(frozen=True)
class Parent:
    """A trained model to start from, and where it came from."""

    state: dict[str, torch.Tensor]
    run_id: str
    """The MLflow run it was trained in ("" for a file)."""
    method: str
    """That run's `method.name` ("" if unknown)."""
    fingerprint: str


def load_parent(spec: str, client: Any) -> Parent:
    """The model named by `init.from_run`: a path to a state_dict, a run id or `runs:/<id>`.

    A state_dict file is loaded with `torch.load(weights_only=True)` (tensors only); a run's
    MLflow model as `mlflow.pytorch.load_model` loads it, which unpickles the net: start only
    from runs of a store you trust.
    """
    from mlflow.exceptions import MlflowException

    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    path = Path(spec).expanduser()
    if path.is_file():
        state = _load(path, spec)
        return Parent(state, "", "", state_fingerprint(state))
    if not spec.startswith("runs:/") and (os.sep in spec or path.suffix):
        raise ConfigError(f"init.from_run: {spec}: no such file")
    run_id = spec.removeprefix("runs:/").strip("/").split("/")[0]
    try:
        run = client.get_run(run_id)
    except MlflowException:
        raise ConfigError(f"init.from_run: no run {run_id!r} in the tracking store") from None
    state = _run_model(client, run_id, spec)
    method = run.data.params.get("method.name", "")
    return Parent(state, run_id, method, state_fingerprint(state))


def _run_model(client: Any, run_id: str, spec: str) -> dict[str, torch.Tensor]:
    """The weights of a run's MLflow model, loaded as `mlflow.pytorch.load_model` loads
    `runs:/<id>/model`: the run's logged model; a run stored before logged models: its
    `model/` artifacts (or, older still, `model/state_dict.pt`)."""
    import mlflow.pytorch
    from mlflow.artifacts import download_artifacts
    from mlflow.exceptions import MlflowException

    run = client.get_run(run_id)
    model = logged_models.find(client, run.info.experiment_id, run_id)
    with tempfile.TemporaryDirectory() as d:
        try:
            if model is not None:
                local = Path(download_artifacts(artifact_uri=model.artifact_location, dst_path=d))
            else:
                local = Path(client.download_artifacts(run_id, MODEL_DIR, d))
        except (MlflowException, OSError):
            raise ConfigError(f"init.from_run: run {run_id} has no model ({MODEL_DIR}/)") from None
        if (local / "MLmodel").is_file():
            net = mlflow.pytorch.load_model(str(local), map_location="cpu")
            return {k: v.detach().clone() for k, v in net.state_dict().items()}
        if not (local / STATE_FILE).is_file():
            raise ConfigError(f"init.from_run: run {run_id} has no model ({MODEL_DIR}/)")
        return _load(local / STATE_FILE, spec)


def _load(path: Path, spec: str) -> dict[str, torch.Tensor]:
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:
        raise ConfigError(f"init.from_run: {spec} is not a readable state_dict ({e})") from e
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ConfigError(f"init.from_run: {spec} is not a state_dict of tensors")
    return state


def start_from(net: nn.Module, parent: Parent) -> None:
    """Copy the parent's parameters into `net` (same architecture, checked)."""
    try:
        load_weights(net, parent.state)
    except ValueError as e:
        raise ConfigError(
            f"init.from_run: the model of {parent.run_id or 'the file'} has {e}"
        ) from None
