"""Put a run's logged model into the MLflow model registry, on demand (training never does):
`python -m tdrg.register RUN [--name NAME] [--uri URI]`.

RUN is a run id, `runs:/<id>` or a run name (the newest run of that name). The registered
model's default name is `tdrg-<env>-<method>`; each call adds a version.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from tdrg.config import DEFAULT_STORE_URI
from tdrg.tracking import TAG_NOTE, TrackingError, open_store
from tdrg.tracking import models as logged_models


class NotRegistered(RuntimeError):
    """The run, or its logged model, is not in the store."""


def find_run(client: Any, spec: str) -> Any:
    """The run `spec` names: an id, `runs:/<id>`, or a run name (the newest of that name)."""
    from mlflow.exceptions import MlflowException

    run_id = spec.removeprefix("runs:/").strip("/").split("/")[0]
    try:
        return client.get_run(run_id)
    except MlflowException:
        pass
    exps = [e.experiment_id for e in client.search_experiments()]
    named = client.search_runs(
        exps, f"attributes.run_name = '{spec}'", order_by=["attributes.start_time DESC"]
    )
    if not named:
        raise NotRegistered(f"no run {spec!r} in the store (give a run id or a run name)")
    return named[0]


def register(client: Any, spec: str, name: str | None = None) -> tuple[str, str, str]:
    """Register the run's logged model; (registered name, version, model id)."""
    import mlflow

    run = find_run(client, spec)
    model = logged_models.find(client, run.info.experiment_id, run.info.run_id)
    if model is None:
        raise NotRegistered(
            f"run {run.info.run_name} ({run.info.run_id}) has no logged model "
            "(it did not finish, or was trained before tdrg logged models)"
        )
    params = model.params or {}
    name = name or f"tdrg-{params.get('env', 'model')}-{params.get('method', 'net')}"
    mlflow.set_tracking_uri(client.tracking_uri)  # the registry resolves models:/ through it
    if not _exists(client, name):
        client.create_registered_model(name)
    mv = client.create_model_version(
        name,
        f"models:/{model.model_id}",
        run_id=run.info.run_id,
        model_id=model.model_id,
        description=run.data.tags.get(TAG_NOTE, "").split("\n")[0] or None,
        await_creation_for=0,
    )
    return name, str(mv.version), str(model.model_id)


def _exists(client: Any, name: str) -> bool:
    from mlflow.exceptions import MlflowException

    try:
        client.get_registered_model(name)
        return True
    except MlflowException:
        return False


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run", help="run id, runs:/<id>, or run name")
    p.add_argument("--name", help="registered model name (default tdrg-<env>-<method>)")
    p.add_argument("--uri", default=DEFAULT_STORE_URI, help="MLflow tracking URI")
    args = p.parse_args(argv)
    try:
        client = open_store(args.uri)
        name, version, model_id = register(client, args.run, args.name)
    except (TrackingError, NotRegistered) as e:
        print(f"tdrg.register: {e}", file=sys.stderr)
        return 2
    print(f"registered {name} version {version} (models:/{model_id}; models:/{name}/{version})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
