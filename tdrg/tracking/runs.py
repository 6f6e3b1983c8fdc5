"""MLflow side of a run: store set-up, naming, batched logging, artifacts, failure marking.

The names written here are the contract in docs/mlflow.md; the report reads only those.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import math
import subprocess
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

from omegaconf import OmegaConf

from tdrg import handover
from tdrg.tracking import models, spool, store_setup
from tdrg.tracking.names import (
    DATASET_RETRIES,
    EXPERIMENT_KIND,
    IDENTITY_TAGS,
    M_FINAL_LOG10_LOSS,
    M_FINAL_LOSS,
    M_LOG10_LOSS,
    M_LOSS,
    METRIC_BATCH,
    OLD_TAGS,
    PARAM_BATCH,
    REPORT_EXPERIMENT,
    STUDIES_EXPERIMENT,
    TAG_EXPERIMENT_KIND,
    TAG_HEARTBEAT,
    TAG_NOTE,
    TAG_NOTE_SHA,
    TAG_OUTPUT_DIR,
    TAG_REASON,
    TAG_RUN_KEY,
    TAG_USER,
    TrackingError,
    current_user,
    logged_value,
    metric_name,
    sqlite_path,
)
from tdrg.tracking.store_setup import store_cause, store_fault

log = logging.getLogger(__name__)

PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""tdrg/: where the commit is read (`git_commit`)."""


def run_name(
    method: str,
    seed: int,
    gamma: float | None = None,
    setting: str = "offline",
    phi: float | None = None,
) -> str:
    """`{method}-s{seed}`, the distinguishing part first (the experiment already names the env);
    then `-g{gamma}` when given (γ other than the env's), `-{setting}` when not offline.
    Residual carries its phi: `residual0.5-s0`."""
    m = f"{method}{phi:g}" if method == "residual" and phi is not None else method
    name = f"{m}-s{seed}"
    if gamma is not None:
        name += f"-g{gamma:g}"
    return name if setting == "offline" else f"{name}-{setting}"


def _artifact_uri(root: str) -> str:
    return root if "://" in root else Path(root).resolve().as_uri()


def open_store(uri: str, retry_seconds: float = 30.0, write: bool = True) -> Any:
    """An MlflowClient on `uri`, creating a local SQLite store (and its schema) if needed.

    On a server (http URI), MLflow's HTTP retries are bounded so that a call to a dead server
    gives up after about `retry_seconds` (tdrg/tracking/spool.py). `write=False` (readers: the
    summary) skips the checks that the store can be written.
    """
    from mlflow.tracking import MlflowClient

    store_setup.check_scheme(uri)
    db = sqlite_path(uri)
    if db is not None and (write or not db.exists()):
        store_setup.prepare_sqlite(db, uri)
    if db is not None:
        store_setup.rehome(db)  # a moved or copied store finds its artifacts again
    if spool.is_remote(uri):
        spool.bound_retries(retry_seconds)
        _check_server(uri, timeout=min(5.0, retry_seconds))
        spool.mark_up(uri)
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
    """The id of experiment `name`, created if missing, with its kind, description and
    runs-table view (tdrg/tracking/view.py).

    Its artifacts go under `artifact_root` for a local store; a server (http URI) keeps its own.
    """
    from mlflow.exceptions import MlflowException

    exp = client.get_experiment_by_name(name)
    if exp is not None:
        if exp.tags.get(TAG_EXPERIMENT_KIND) != EXPERIMENT_KIND:
            client.set_experiment_tag(exp.experiment_id, TAG_EXPERIMENT_KIND, EXPERIMENT_KIND)
        return exp.experiment_id
    remote = str(client.tracking_uri).startswith(("http://", "https://"))
    db = sqlite_path(str(client.tracking_uri))
    if not artifact_root and db is not None:
        artifact_root = str(db.parent / store_setup.ARTIFACTS)  # beside the store, not the cwd
    location = None if remote or not artifact_root else f"{_artifact_uri(artifact_root)}/{name}"
    try:
        return client.create_experiment(
            name, artifact_location=location, tags=experiment_tags(name)
        )
    except MlflowException:  # another job created it first
        exp = client.get_experiment_by_name(name)
        if exp is None:
            raise
        return exp.experiment_id


def experiment_tags(name: str, env: str | None = None) -> dict[str, str]:
    """Kind, description and view of a tdrg experiment (`env` read from `tdrg-<env>` if not
    given; an unknown env gets every column)."""
    from tdrg.tracking import view

    if name == REPORT_EXPERIMENT:  # no training description, no comparison view
        return _noted({TAG_EXPERIMENT_KIND: EXPERIMENT_KIND}, view.REPORT_DESCRIPTION)
    if name == STUDIES_EXPERIMENT:
        return _noted({TAG_EXPERIMENT_KIND: EXPERIMENT_KIND}, view.STUDIES_DESCRIPTION)
    env = env or name.removeprefix("tdrg-")
    tags = {TAG_EXPERIMENT_KIND: EXPERIMENT_KIND, **view.view_tags(env)}
    return _noted(tags, view.description(env))


def _noted(tags: dict[str, str], note: str) -> dict[str, str]:
    return {**tags, TAG_NOTE: note, TAG_NOTE_SHA: _sha(note)}


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def refresh_experiment_tags(client: Any, exp: Any, tags: dict[str, str]) -> None:
    from tdrg.tracking import view

    """Bring an existing experiment's tdrg tags up to date, except a description its user
    edited (its hash is not the one tdrg recorded): that one is never written over."""
    note = exp.tags.get(TAG_NOTE)
    legacy = {view.description(exp.name.removeprefix("tdrg-")), tags.get(TAG_NOTE)}
    # a note tdrg wrote before it recorded hashes (the training text, on any tdrg experiment)
    edited = note is not None and _sha(note) != exp.tags.get(TAG_NOTE_SHA) and note not in legacy
    for k, v in tags.items():
        if edited and k in (TAG_NOTE, TAG_NOTE_SHA):
            continue
        if exp.tags.get(k) != v:
            client.set_experiment_tag(exp.experiment_id, k, v)


@functools.cache
def git_commit() -> str:
    """The commit of the tdrg checkout ('+dirty' when it has changes), or 'unknown': recorded
    as information (a run's identity is tdrg/identity.py's, which needs no git)."""
    here = PACKAGE_DIR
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
    return handover.get("id") or f"single-{time.strftime('%Y%m%d-%H%M%S')}"


class TrackedRun:
    """One MLflow run: params, batched metrics and artifacts; FAILED with its reason on error.

    With `run_id` it reopens that (KILLED) run to resume it: metric points the run already
    has (up to each key's last logged step) are not logged again. When its server goes away,
    the run writes to a local spool instead (`_send`, tdrg/tracking/spool.py).
    """

    def __init__(
        self,
        client: Any,
        experiment: str,
        name: str,
        tags: dict[str, str],
        experiment_name: str = "",
        run_id: str | None = None,
        system_metrics: bool = False,
    ) -> None:
        from tdrg.tracking import liveness

        self.client = client
        from tdrg.tracking.sweeps import parent_tags

        tags = {TAG_USER: current_user(), **parent_tags(), **tags, **liveness.owner_tags()}
        self._skip: dict[str, int] = {}
        self._metrics: list[Any] = []
        self._top: list[Any] = []
        """The points already sent at the highest step so far (`link_to_model`)."""
        self._error: BaseException | None = None
        self._beat = time.monotonic()
        self._beats = 0
        self._artifacts: list[str] = []
        self.seconds = 0.0
        """Wall time spent in calls to the store (for the overhead benchmark)."""
        self._start = (experiment, experiment_name, name, dict(tags))
        """What a spool records so that a replay can re-create the run."""
        self.spool: spool.Spool | None = None
        """Set once the server is gone: where the run's data goes instead."""
        self.run: Any = None
        self.run_id: str = ""
        self.resumed = run_id is not None
        if run_id is None:

            def create() -> None:
                self.run = client.create_run(experiment, run_name=name, tags=tags)
                self.run_id = self.run.info.run_id

            self._send(create, lambda s: None)  # no server: spooled under a placeholder id
        else:
            self._skip = _last_steps(client, run_id)
            client.update_run(run_id, status="RUNNING")
            self.run = client.get_run(run_id)
            self.run_id = run_id
            self.set_tags(tags)
            if TAG_REASON in self.run.data.tags:  # why it stopped last time: no longer true
                client.delete_tag(run_id, TAG_REASON)
        # one monitor per process: the members of a stacked job share the machine it measures
        alone = not MONITORED
        self._monitor = (
            self._system_metrics() if system_metrics and alone and self.spool is None else None
        )

    def _system_metrics(self) -> Any:
        """MLflow's system-metrics thread for this run (None where it cannot start)."""
        try:
            from mlflow.system_metrics.system_metrics_monitor import SystemMetricsMonitor

            logging.getLogger("mlflow.system_metrics").setLevel(logging.WARNING)  # no chatter

            monitor = SystemMetricsMonitor(
                self.run_id,
                resume_logging=self.resumed,
                tracking_uri=str(self.client.tracking_uri),
            )
            monitor.start()
            MONITORED.add(self.run_id)
            return monitor
        except Exception as e:  # psutil missing, ...: the run goes on without them
            log.debug("no system metrics for run %s: %s", self.run_id, e)
            return None

    def _stop_system_metrics(self) -> None:
        if self._monitor is not None:
            self._monitor.finish()
            self._monitor = None
            MONITORED.discard(self.run_id)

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
        if self.resumed:
            _check_unchanged(self.run, items)
        for i in range(0, len(items), PARAM_BATCH):
            batch = items[i : i + PARAM_BATCH]
            self._send(
                lambda b=batch: self.client.log_batch(self.run_id, params=b),
                lambda s, b=batch: s.params({p.key: p.value for p in b}),
            )

    def set_tags(self, tags: dict[str, Any]) -> None:
        from mlflow.entities import RunTag

        items = [RunTag(k, str(v)[:5000]) for k, v in tags.items()]
        for i in range(0, len(items), PARAM_BATCH):
            batch = items[i : i + PARAM_BATCH]
            self._send(
                lambda b=batch: self.client.log_batch(self.run_id, tags=b),
                lambda s, b=batch: s.tags({t.key: t.value for t in b}),
            )

    def metric(self, key: str, value: float, step: int = 0) -> None:
        """Queue one metric point under its logged name (names.metric_name: a legacy `loss` is
        `train/loss`; `final_loss` also gives `final/log10_loss`); points go in batches."""
        from mlflow.entities import Metric

        name = metric_name(key)
        if name is None:
            return
        value = logged_value(key, float(value))
        if self._skip and int(step) <= self._skip.get(name, -1):
            return  # a resumed run already has this point
        now, step = int(time.time() * 1000), int(step)
        self._metrics.append(Metric(name, value, now, step))
        if name == M_FINAL_LOSS:
            log10 = round(math.log10(value), 3) if value > 0 else float("nan")
            self._metrics.append(Metric(M_FINAL_LOG10_LOSS, log10, now, step))
        if name == M_LOSS:
            log10 = round(math.log10(value), 4) if value > 0 else float("nan")
            self._metrics.append(Metric(M_LOG10_LOSS, log10, now, step))
        if len(self._metrics) >= METRIC_BATCH:
            self.flush()

    def metrics(self, values: dict[str, float], step: int = 0) -> None:
        for k, v in values.items():
            self.metric(k, v, step)

    def link_to_model(self, model_id: str, step: int) -> None:
        """Link the run's metric points at `step` (its logged model's) to the model: queued ones
        go with the link, ones already sent are sent again with it (the store keeps an identical
        point of a run once and adds the model's)."""
        from mlflow.entities import Metric

        self._metrics = [
            Metric(m.key, m.value, m.timestamp, m.step, model_id=model_id) if m.step == step else m
            for m in self._metrics
        ]
        sent = [m for m in self._top if m.step == step]
        if sent:
            self._send(lambda: models.link_metrics(self.client, self.run_id, model_id, sent), _no)

    def identity(self) -> dict[str, str]:
        """The run's identity tags as it was started with them (names.IDENTITY_TAGS)."""
        tags = self._start[3]
        return {k: tags[k] for k in IDENTITY_TAGS if k in tags}

    def model(
        self, where: Path, step: int, params: dict[str, str], tags: dict[str, str]
    ) -> str | None:
        """Log the saved MLflow model folder `where` as the run's logged model (models.log),
        or into its spool once the server is gone (a replay logs it); the model's id, or None
        when spooled."""
        model_id: list[str] = []

        def send() -> None:
            model_id.append(
                models.log(self.client, self.run_id, self._start[0], where, step, params, tags)
            )

        self._send(send, lambda s: s.model(where, step, params, tags))
        return model_id[0] if model_id else None

    def flush(self) -> None:
        while self._metrics:
            batch, self._metrics = self._metrics[:METRIC_BATCH], self._metrics[METRIC_BATCH:]
            self._remember_top(batch)
            self._send(
                lambda b=batch: self.client.log_batch(self.run_id, metrics=b),
                lambda s, b=batch: s.metrics(b),
            )

    def _remember_top(self, batch: list[Any]) -> None:
        """Keep the sent points of the highest step so far (a model logged there links them)."""
        top = max((m.step for m in batch), default=-1)
        if self._top and top < self._top[0].step:
            return
        if not self._top or top > self._top[0].step:
            self._top = []
        self._top += [m for m in batch if m.step == top]

    def heartbeat(self, force: bool = False) -> None:
        """Count the run's heartbeat up (at most every liveness.heartbeat_seconds())."""
        from tdrg.tracking import liveness

        if force or time.monotonic() - self._beat >= liveness.heartbeat_seconds():
            self._beat = time.monotonic()
            self._beats += 1
            self.set_tags({TAG_HEARTBEAT: str(self._beats)})

    def missing_artifacts(self) -> list[str]:
        """Artifacts this run logged that its store no longer lists (a removed folder)."""
        if self.spool is not None or spool.is_down(str(self.client.tracking_uri)):
            return []  # the spool holds them; a replay sends them
        listed: dict[str, set[str]] = {}
        missing = []
        for rel in self._artifacts:
            folder = str(Path(rel).parent) if "/" in rel else None
            if folder not in listed:
                try:
                    listed[folder] = {
                        f.path for f in self.client.list_artifacts(self.run_id, folder)
                    }
                except Exception:
                    listed[folder] = set()
            if rel not in listed[folder]:
                missing.append(rel)
        return missing

    def artifact(self, path: str | Path, artifact_path: str | None = None) -> None:
        folder = (artifact_path or "").strip("/").removeprefix(".").strip("/")
        name = Path(path).name
        self._artifacts.append(f"{folder}/{name}" if folder else name)
        self._send(
            lambda: self.client.log_artifact(self.run_id, str(path), artifact_path),
            lambda s: s.artifact(path, artifact_path),
        )

    def dataset(self, name: str, digest: str, size: int, source: str) -> None:
        """Log the training data as an MLflow dataset input (the UI's Dataset column)."""
        import json

        from mlflow.entities import Dataset, DatasetInput, InputTag

        ds = Dataset(name, digest, "tdrg", source, profile=json.dumps({"num_rows": int(size)}))
        tag = InputTag("mlflow.data.context", "training")
        for attempt in range(DATASET_RETRIES):
            try:
                self._send(
                    lambda: self.client.log_inputs(self.run_id, datasets=[DatasetInput(ds, [tag])]),
                    lambda s: s.dataset(name, digest, source, ds.profile, tag.value),
                )
                return
            except spool.SpoolWriteError:
                raise
            except Exception as e:  # parallel jobs creating the same dataset row at once
                if attempt == DATASET_RETRIES - 1:
                    log.warning("run %s: dataset input not logged: %s", self.run_id, e)
                    return
                time.sleep(0.1 * (attempt + 1))

    def text(self, text: str, artifact_file: str) -> None:
        self._artifacts.append(artifact_file)
        self._send(
            lambda: self.client.log_text(self.run_id, text, artifact_file),
            lambda s: s.text(text, artifact_file),
        )

    def __enter__(self) -> TrackedRun:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        lost: ArtifactsMissing | None = None
        if exc is None and self._error is None and (missing := self.missing_artifacts()):
            lost = self._error = ArtifactsMissing(
                f"run {self.run_id} is marked FAILED: artifacts it logged are missing from the "
                f"store ({', '.join(missing)}); was its artifact folder removed?"
            )
        if exc is None and self._error is not None:
            exc, exc_type, tb = self._error, type(self._error), self._error.__traceback__
        self._stop_system_metrics()
        if exc is None:
            self._end("FINISHED")
        else:
            self._end_with(exc, exc_type, tb)
        if lost is not None:
            raise lost  # the job fails too: its results are not all in the store

    def _end(self, status: str) -> None:
        """Flush, then the final status; the status is sent even when the flush fails."""
        try:
            self.flush()
        finally:
            self._send(
                lambda: self.client.set_terminated(self.run_id, status),
                lambda s: s.terminated(status),
            )
        ENDED[self.run_id] = status

    def _end_with(
        self, exc: BaseException, exc_type: type[BaseException] | None, tb: TracebackType | None
    ) -> None:
        """End with `exc`'s status, reason and error.txt (a refused resume: KILLED, as it
        was). What the store refuses now is logged, never raised over `exc`, and what can be
        written still is (a failing error.txt does not skip the flush)."""
        fault = store_fault(exc)
        killed = fault or isinstance(exc, KeyboardInterrupt | ParamsChanged)
        status = TRIED[self.run_id] = "KILLED" if killed else "FAILED"
        if isinstance(exc, KeyboardInterrupt):
            self._metrics.clear()  # the checkpoint flushed what the resumed run will not redo
        why = f"store fault: {store_cause(exc)}; {RESUMABLE}" if fault else _reason(exc)
        self._try("its status reason", lambda: self.set_tags({TAG_REASON: why}))
        if not isinstance(exc, ParamsChanged):
            text = "".join(traceback.format_exception(exc_type, exc, tb))
            if not self._try("error.txt", lambda: self.text(text, "error.txt")):
                self._artifacts.remove("error.txt")
        self._try(f"its {status} status", lambda: self._end(status))

    def _try(self, what: str, call: Callable[[], None]) -> bool:
        try:
            call()
            return True
        except Exception as e:
            said = store_cause(e) if store_fault(e) else spool.first_line(e)
            log.warning("run %s: %s not recorded: %s", self.run_id, what, said)
            NOT_RECORDED.setdefault(self.run_id, []).append(f"{what}: {store_cause(e)}")
            return False

    def _send(self, call: Callable[[], Any], spooled: Callable[[spool.Spool], None]) -> None:
        """`call` the store; once its server is gone (here or in another run of this process),
        `spooled` writes the same data into the run's spool instead."""
        uri = str(self.client.tracking_uri)
        with self._timed():
            if self.spool is None:
                try:
                    if not spool.is_down(uri):
                        call()
                        return
                except Exception as e:
                    if not (spool.is_remote(uri) and spool.server_down(e)):
                        raise
                    spool.mark_down(uri, e)
                self.spool = self._open_spool(uri)
            spooled(self.spool)

    def _open_spool(self, uri: str) -> spool.Spool:
        experiment, experiment_name, name, tags = self._start
        placeholder = self.run is None
        self.run_id = self.run_id or spool.placeholder_id()
        sp = spool.Spool.create(
            tags.get(TAG_OUTPUT_DIR) or ".",
            uri=uri,
            run_id=self.run_id,
            run_name=name,
            experiment_id=experiment,
            experiment_name=experiment_name,
            tags=tags,
            start_time=int(time.time() * 1000) if placeholder else self.run.info.start_time,
            placeholder=placeholder,
            reason=spool.reason(uri),
        )
        log.warning(
            "run %s (%s): tracking server %s unreachable (%s); spooling its data to %s",
            name,
            self.run_id,
            uri,
            spool.reason(uri),
            sp.root,
        )
        return sp


ENDED: dict[str, str] = {}
"""Run id -> the status this process recorded for it at its end (absent: none could be)."""
TRIED: dict[str, str] = {}
"""Run id -> the status this process tried to end it with (what an unrecorded end says)."""
NOT_RECORDED: dict[str, list[str]] = {}
"""Run id -> what of its end the store refused (what a failure's last line must not claim)."""


def _no(_spool: spool.Spool) -> None:
    """Nothing to spool: a spooled run's replay links its model's metrics itself."""


def ending(run_id: str) -> str:
    """How run `run_id` ended in this process, as a failure's last line says it."""
    refused = NOT_RECORDED.get(run_id, [])
    if run_id not in ENDED:
        why = refused[-1].split(": ", 1)[-1] if refused else "its end was not reached"
        return f"could not be marked {TRIED.get(run_id, 'FAILED')} ({why})"
    said = f"is marked {ENDED[run_id]}"
    if ENDED[run_id] != "FAILED":
        return said
    lost = [r for r in refused if r.startswith("error.txt")]
    return f"{said}, without error.txt ({lost[0][11:]})" if lost else f"{said}, with error.txt"


RESUMABLE = "KILLED, resumable from its last checkpoint: run the same command once it is fixed"
"""What a run stopped by a store fault is (the run is whole; the store was not)."""


def _reason(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}".strip()


class ParamsChanged(TrackingError):
    """A resumed run would log a param with another value than it has: refused in one line;
    the run stays as it was (KILLED, resumable with the old value)."""


def _check_unchanged(run: Any, items: list[Any]) -> None:
    have = run.data.params
    changed = [p for p in items if p.key in have and have[p.key] != p.value]
    if changed:
        diff = ", ".join(f"{p.key}={have[p.key]} (now {p.value})" for p in changed)
        raise ParamsChanged(
            f"run {run.info.run_id} was started with {diff}; MLflow keeps a run's params: "
            "rerun with the old value to resume it, or resume=false to train anew"
        )


class ArtifactsMissing(TrackingError):
    """An artifact the run wrote is not in the store at its end: the run fails, not FINISHED."""


def _last_steps(client: Any, run_id: str) -> dict[str, int]:
    """The last logged step of each metric key of a run."""
    keys = client.get_run(run_id).data.metrics
    return {k: max(m.step for m in client.get_metric_history(run_id, k)) for k in keys}


MONITORED: set[str] = set()
"""Runs of this process whose system metrics are being logged (at most one at a time)."""


class Experiment:
    """An MLflow experiment in an open store: where a job's runs are created."""

    def __init__(
        self, client: Any, experiment_id: str, name: str = "", system_metrics: bool = False
    ) -> None:
        self.client, self.experiment_id, self.name = client, experiment_id, name
        self.system_metrics = system_metrics

    def start_run(self, name: str, tags: dict[str, str], run_id: str | None = None) -> TrackedRun:
        """A new RUNNING run (or `run_id` reopened to resume); use it as a context manager so
        it always ends with a status."""
        return TrackedRun(
            self.client, self.experiment_id, name, tags, self.name, run_id, self.system_metrics
        )

    def find(self, key: str) -> Any | None:
        """The newest run with run key `key` in this experiment (tagged under the key's name
        now, else under its older name), or None."""
        for tag in (TAG_RUN_KEY, OLD_TAGS[TAG_RUN_KEY]):
            runs = self.client.search_runs(
                [self.experiment_id],
                filter_string=f"tags.`{tag}` = '{key}'",
                order_by=["attributes.start_time DESC"],
                max_results=1,
            )
            if runs:
                return runs[0]
        return None


def open_experiment(cfg: Any, system_metrics: bool = False) -> Experiment:
    """The experiment named by a TrackingConfig, in its store (both created if missing), whose
    runs log MLflow's system metrics if `system_metrics`."""
    client = open_store(cfg.uri, getattr(cfg, "retry_seconds", 30.0))
    # MLflow logs each database error with its traceback before raising it; a training job
    # says a broken store's cause in one line (store_setup.store_cause), so those are noise
    logging.getLogger("mlflow.store.db.utils").setLevel(logging.CRITICAL)
    exp_id = experiment_id(client, cfg.experiment, cfg.artifact_root)
    return Experiment(client, exp_id, cfg.experiment, system_metrics)


def config_yaml(cfg: Any) -> str:
    """The resolved config of a run as YAML (its `config.yaml` artifact)."""
    return OmegaConf.to_yaml(OmegaConf.structured(cfg))
