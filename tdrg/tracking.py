"""MLflow side of a run: store set-up, naming, batched logging, artifacts, failure marking.

The names written here are the contract in docs/mlflow.md; the report reads only those.
"""

from __future__ import annotations

import logging
import os
import subprocess
import time
import traceback
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)

SWEEP_ENV = "TDRG_SWEEP_ID"
TAG_SWEEP = "tdrg.sweep"
TAG_COMMIT = "tdrg.git_commit"
TAG_REASON = "tdrg.status_reason"
TAG_OUTPUT_DIR = "tdrg.output_dir"
TAG_STACK = "tdrg.stacked"
TAG_EXPERIMENT = "tdrg.experiment"
TAG_INIT_RUN = "tdrg.init_run"
TAG_FINAL_FINGERPRINT = "tdrg.final_fingerprint"
TAG_EXPERIMENT_KIND = "mlflow.experimentKind"
EXPERIMENT_KIND = "custom_model_development"
"""The MLflow UI opens experiments of this kind on their runs table (not the GenAI onboarding)."""
METRIC_BATCH = 1000  # MLflow's limit of metrics per log_batch call
PARAM_BATCH = 100  # ... and of params
DATASET_RETRIES = 5
"""Two jobs logging one new dataset at the same moment race on its row; the loser retries."""


class TrackingError(RuntimeError):
    """The tracking store cannot be used (unreachable server, bad URI)."""


def run_name(
    env: str, method: str, gamma: float, setting: str, seed: int, phi: float | None = None
) -> str:
    """`{env}-{method}-g{gamma}-{setting}-s{seed}`; residual carries its phi: `residual0.5`."""
    m = f"{method}{phi:g}" if method == "residual" and phi is not None else method
    return f"{env}-{m}-g{gamma:g}-{setting}-s{seed}"


def _local_sqlite_path(uri: str) -> Path | None:
    if uri.startswith("sqlite:///"):
        return Path(uri[len("sqlite:///") :])
    return None


def _artifact_uri(root: str) -> str:
    return root if "://" in root else Path(root).resolve().as_uri()


def open_store(uri: str, write: bool = True) -> Any:
    """An MlflowClient on `uri`, creating a local SQLite store (and its schema) if needed.

    `write=False` (readers: the summary) skips the checks that the store can be written."""
    from mlflow.tracking import MlflowClient

    from tdrg import store_setup  # checks and atomic schema set-up, in one line each

    store_setup.check_scheme(uri)
    db = _local_sqlite_path(uri)
    if db is not None and (write or not db.exists()):
        store_setup.prepare_sqlite(db, uri)
    if uri.startswith(("http://", "https://")):
        _check_server(uri)
    try:
        client = MlflowClient(tracking_uri=uri)
        client.search_experiments(max_results=1)
    except Exception as e:  # connection refused, bad scheme, unreadable DB, ...
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise TrackingError(f"tracking store {uri!r} is not usable: {first}") from e
    return client


def _check_server(uri: str, timeout: float = 5.0) -> None:
    """Fail in seconds, not after MLflow's minutes of retries, when a server is unreachable."""
    import requests

    try:
        requests.get(uri.rstrip("/") + "/health", timeout=timeout).raise_for_status()
    except requests.RequestException as e:
        raise TrackingError(f"tracking server {uri} is unreachable ({type(e).__name__})") from e


def experiment_id(client: Any, name: str, artifact_root: str | None) -> str:
    """The id of experiment `name`, created if missing.

    Its artifacts go under `artifact_root` for a local store; a server (http URI) keeps its own.
    """
    from mlflow.exceptions import MlflowException

    exp = client.get_experiment_by_name(name)
    if exp is not None:
        if exp.tags.get(TAG_EXPERIMENT_KIND) != EXPERIMENT_KIND:
            client.set_experiment_tag(exp.experiment_id, TAG_EXPERIMENT_KIND, EXPERIMENT_KIND)
        return exp.experiment_id
    remote = str(client.tracking_uri).startswith(("http://", "https://"))
    location = None if remote or not artifact_root else f"{_artifact_uri(artifact_root)}/{name}"
    try:
        return client.create_experiment(
            name, artifact_location=location, tags={TAG_EXPERIMENT_KIND: EXPERIMENT_KIND}
        )
    except MlflowException:  # another job created it first
        exp = client.get_experiment_by_name(name)
        if exp is None:
            raise
        return exp.experiment_id


def git_commit() -> str:
    """The commit of the tdrg checkout ('+dirty' when it has changes), or 'unknown'."""
    here = Path(__file__).resolve().parent
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
        if sha.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
        )
        return sha.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def sweep_id() -> str:
    """The id of the current Hydra multirun (set by StoreCallback), or a fresh single-run id."""
    return os.environ.get(SWEEP_ENV) or f"single-{time.strftime('%Y%m%d-%H%M%S')}"


class TrackedRun:
    """One MLflow run: params, batched metrics and artifacts; FAILED with its reason on error."""

    def __init__(self, client: Any, experiment: str, name: str, tags: dict[str, str]) -> None:
        self.client = client
        self.run = client.create_run(experiment, run_name=name, tags=tags)
        self.run_id: str = self.run.info.run_id
        self._metrics: list[Any] = []
        self._error: BaseException | None = None
        self.seconds = 0.0
        """Wall time spent in calls to the store (for the overhead benchmark)."""

    def fail(self, error: BaseException) -> None:
        """Mark the run FAILED with `error` when it closes (one member of a stacked group)."""
        self._error = error

    @contextmanager
    def _timed(self) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds += time.perf_counter() - t0

    def log_params(self, params: dict[str, Any]) -> None:
        from mlflow.entities import Param

        items = [Param(k, str(v)[:6000]) for k, v in sorted(params.items())]
        with self._timed():
            for i in range(0, len(items), PARAM_BATCH):
                self.client.log_batch(self.run_id, params=items[i : i + PARAM_BATCH])

    def set_tags(self, tags: dict[str, Any]) -> None:
        from mlflow.entities import RunTag

        items = [RunTag(k, str(v)[:5000]) for k, v in tags.items()]
        with self._timed():
            for i in range(0, len(items), PARAM_BATCH):
                self.client.log_batch(self.run_id, tags=items[i : i + PARAM_BATCH])

    def metric(self, key: str, value: float, step: int = 0) -> None:
        """Queue one metric point; points go to the store in batches."""
        from mlflow.entities import Metric

        self._metrics.append(Metric(key, float(value), int(time.time() * 1000), int(step)))
        if len(self._metrics) >= METRIC_BATCH:
            self.flush()

    def metrics(self, values: dict[str, float], step: int = 0) -> None:
        for k, v in values.items():
            self.metric(k, v, step)

    def flush(self) -> None:
        with self._timed():
            while self._metrics:
                batch, self._metrics = self._metrics[:METRIC_BATCH], self._metrics[METRIC_BATCH:]
                self.client.log_batch(self.run_id, metrics=batch)

    def artifact(self, path: str | Path, artifact_path: str | None = None) -> None:
        with self._timed():
            self.client.log_artifact(self.run_id, str(path), artifact_path)

    def dataset(self, name: str, digest: str, size: int, source: str) -> None:
        """Log the training data as an MLflow dataset input (the UI's Dataset column)."""
        import json

        from mlflow.entities import Dataset, DatasetInput, InputTag

        ds = Dataset(name, digest, "tdrg", source, profile=json.dumps({"num_rows": int(size)}))
        tag = InputTag("mlflow.data.context", "training")
        for attempt in range(DATASET_RETRIES):
            try:
                with self._timed():
                    self.client.log_inputs(self.run_id, datasets=[DatasetInput(ds, [tag])])
                return
            except Exception as e:  # parallel jobs creating the same dataset row at once
                if attempt == DATASET_RETRIES - 1:
                    log.warning("run %s: dataset input not logged: %s", self.run_id, e)
                    return
                time.sleep(0.1 * (attempt + 1))

    def text(self, text: str, artifact_file: str) -> None:
        with self._timed():
            self.client.log_text(self.run_id, text, artifact_file)

    def __enter__(self) -> TrackedRun:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        status = "FINISHED"
        if exc is None and self._error is not None:
            exc, exc_type, tb = self._error, type(self._error), self._error.__traceback__
        try:
            if exc is not None:
                status = "KILLED" if isinstance(exc, KeyboardInterrupt) else "FAILED"
                reason = f"{type(exc).__name__}: {exc}".strip()
                self._metrics.clear() if status == "KILLED" else None
                self.set_tags({TAG_REASON: reason})
                self.text("".join(traceback.format_exception(exc_type, exc, tb)), "error.txt")
            self.flush()
        finally:
            self.client.set_terminated(self.run_id, status)


class Experiment:
    """An MLflow experiment in an open store: where a job's runs are created."""

    def __init__(self, client: Any, experiment_id: str) -> None:
        self.client, self.experiment_id = client, experiment_id

    def start_run(self, name: str, tags: dict[str, str]) -> TrackedRun:
        """A new RUNNING run; use it as a context manager so it always ends with a status."""
        return TrackedRun(self.client, self.experiment_id, name, tags)


def open_experiment(cfg: Any) -> Experiment:
    """The experiment named by a TrackingConfig, in its store (both created if missing)."""
    client = open_store(cfg.uri)
    return Experiment(client, experiment_id(client, cfg.experiment, cfg.artifact_root))


def config_yaml(cfg: Any) -> str:
    """The resolved config of a run as YAML (its `config.yaml` artifact)."""
    return OmegaConf.to_yaml(OmegaConf.structured(cfg))


class StoreCallback(Callback):
    """Create the tracking store before any job starts, so parallel jobs never race for it;
    at a sweep's start, give it an id and record its size for the progress lines."""

    def _prepare(self, config: DictConfig) -> None:
        uri = OmegaConf.select(config, "tracking.uri")
        if uri:
            try:
                open_store(str(uri))
            except TrackingError as e:  # stop before any job starts (or is submitted)
                from tdrg.config import refuse

                refuse(str(e))

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        self._prepare(config)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from tdrg.progress import start_sweep

        os.environ[SWEEP_ENV] = f"sweep-{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:6]}"
        params = OmegaConf.select(config, "hydra.sweeper.params") or {}
        params = OmegaConf.to_container(params, resolve=True) if params else {}
        start_sweep(params, list(OmegaConf.select(config, "hydra.overrides.task") or []))
        self._prepare(config)
