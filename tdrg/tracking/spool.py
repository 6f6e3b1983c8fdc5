"""When the tracking server goes away: bounded retries and a local spool (written here).

A `TrackedRun` on an http(s) store calls the server until one call fails after MLflow's
retries (bounded by `tracking.retry_seconds`, `bound_retries`) with a sign that the server is
gone (`server_down`: connection refused or reset, timeouts, 5xx). From then on the run, and
every other run of the process on that URI, writes what it would have sent into
`<job output dir>/unsent/<run_id>/` (`Spool`; the current folder stands in for a missing output
dir): `events.jsonl`, one JSON object a line (the first, `run`, says how to find or re-create
the run), and `artifacts/`, copies of its files.
The job goes on training, and ends with `Unsent` (one line, exit code 3 from the CLI). A spool
that cannot be written (a full disk) stops the job at once with `SpoolWriteError`: the run is
KILLED and resumable, and what it spooled up to its last checkpoint is taken in by the rerun.

`python -m tdrg.tracking replay DIR [--uri URI]` (tdrg/tracking/replay.py) sends each spooled
run under DIR to the server; see docs/server.md.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tdrg.tracking.names import error_chain

log = logging.getLogger(__name__)

EVENTS = "events.jsonl"
ARTIFACTS = "artifacts"
MODEL = "model"
"""The spooled logged model's folder (an MLflow model, as `mlflow.pytorch.save_model` wrote it)."""
PLACEHOLDER = "unsent-"
"""Prefix of the local id of a run the server never created."""


def is_remote(uri: str) -> bool:
    return str(uri).startswith(("http://", "https://"))


# --- bounded retries ----------------------------------------------------------------------


@dataclass(frozen=True)
class RetryPlan:
    """MLflow's HTTP knobs for a budget: a call gives up after at most about `seconds`."""

    seconds: float
    retries: int
    """Retries after the first try (MLFLOW_HTTP_REQUEST_MAX_RETRIES)."""
    timeout: int
    """Seconds a try may wait to connect, then for the answer (MLFLOW_HTTP_REQUEST_TIMEOUT)."""
    backoff: int = 1
    """urllib3 sleeps 0, 2, 4, ... × this between tries (MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR)."""

    @property
    def sleeps(self) -> int:
        return self.backoff * (2**self.retries - 2) if self.retries else 0

    @property
    def worst(self) -> int:
        """A call's longest wait: every try times out, plus the sleeps between them."""
        return (self.retries + 1) * self.timeout + self.sleeps

    def env(self) -> dict[str, str]:
        return {
            "MLFLOW_HTTP_REQUEST_MAX_RETRIES": str(self.retries),
            "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": str(self.backoff),
            "MLFLOW_HTTP_REQUEST_BACKOFF_JITTER": "0",
            "MLFLOW_HTTP_REQUEST_TIMEOUT": str(self.timeout),
        }


def retry_plan(seconds: float) -> RetryPlan:
    """Spend at most a third of `seconds` sleeping between tries (what rides out a restart:
    a refused connection fails at once), the rest on the tries' timeouts."""
    retries = 0
    while retries < 10:  # MLflow allows 10 at most
        more, sleeps = retries + 1, 2 ** (retries + 1) - 2
        if sleeps > seconds / 3 or (more + 1) + sleeps > seconds:  # each try 1 s at least
            break
        retries = more
    sleeps = 2**retries - 2 if retries else 0
    timeout = max(1, int((seconds - sleeps) // (retries + 1)))
    return RetryPlan(seconds, retries, timeout)


def bound_retries(seconds: float) -> RetryPlan:
    """Set MLflow's HTTP retry and timeout knobs (environment variables it reads on every
    call; its sessions are cached per knob values, so a change takes effect at once)."""
    plan = retry_plan(seconds)
    os.environ.update(plan.env())
    return plan


# --- is the server gone? --------------------------------------------------------------------


def server_down(error: BaseException) -> bool:
    """Whether `error` (from an MLflow client call) means the server is unreachable or failing:
    connection errors, timeouts, retries exhausted on 5xx, or a 5xx answer. A 4xx (a bad
    request: the server is there) is not."""
    import requests
    import urllib3.exceptions as u3
    from mlflow.exceptions import MlflowException, RestException

    for e in error_chain(error):
        if isinstance(
            e,
            requests.ConnectionError
            | requests.Timeout
            | requests.exceptions.RetryError
            | u3.MaxRetryError
            | u3.ProtocolError
            | u3.NewConnectionError
            | ConnectionError
            | TimeoutError,
        ):
            return True
        response = getattr(e, "response", None)
        if isinstance(e, requests.HTTPError) and response is not None:
            return response.status_code >= 500
        if isinstance(e, MlflowException):
            text = str(e.message)
            if text.startswith("API request to") and " failed with exception " in text:
                return True  # the catch-all of MLflow's http_request: no answer at all
            if text.startswith("API request to") and " failed with timeout " in text:
                return True
            answered = isinstance(e, RestException) or text.startswith("API request to endpoint")
            if answered and e.get_http_status_code() >= 500:
                return True
    return False


def first_line(error: BaseException) -> str:
    text = str(error).strip()
    return f"{type(error).__name__}: {text.splitlines()[0]}" if text else type(error).__name__


# --- process state: which servers are down, which spools were written ---------------------

_down: dict[str, str] = {}
"""URI -> the first failure's reason: every run of the process skips a server once it is gone."""
_written: list[Path] = []


def _forget() -> None:
    """A forked child (a sweep's worker) finds servers down and spools written for itself."""
    _down.clear()
    _written.clear()


os.register_at_fork(after_in_child=_forget)


def mark_down(uri: str, error: BaseException) -> None:
    _down.setdefault(uri, first_line(error))


def is_down(uri: str) -> bool:
    return uri in _down


def reason(uri: str) -> str:
    """Why the server at `uri` counts as gone (the first failed call's error)."""
    return _down.get(uri, "")


def mark_up(uri: str) -> None:
    """The server answered again (a new job's store check): runs call it again."""
    _down.pop(uri, None)


class SpoolWriteError(OSError):
    """A spool write failed (a full or failing disk): the run's data is not all in the spool,
    so the job stops here rather than train on into data it cannot keep."""


@contextmanager
def _writing(path: Path) -> Iterator[None]:
    try:
        yield
    except SpoolWriteError:
        raise
    except OSError as e:
        raise SpoolWriteError(e.errno, e.strerror, str(path)) from e  # not a copy's source


def write_failed(error: BaseException) -> bool:
    """Whether `error` is, or was caused by, a spool write that failed."""
    return any(isinstance(e, SpoolWriteError) for e in error_chain(error))


class Unsent(RuntimeError):
    """The job's runs trained, but some of their data is in a spool, not in the store."""

    def __init__(self, uri: str, dirs: list[Path], sweep: Path | None = None) -> None:
        where = sweep or (dirs[0] if len(dirs) == 1 else dirs[0].parent)
        self.uri, self.dirs, self.sweep, self.where = uri, dirs, sweep, where
        super().__init__(
            f"tracking server {uri} unreachable; run data spooled to {where}; "
            f"replay with: python -m tdrg.tracking replay {where}"
        )

    def __reduce__(self) -> tuple[Any, ...]:  # a sweep's launcher sends it between processes
        return (type(self), (self.uri, self.dirs, self.sweep))

    def in_sweep(self, sweep_dir: str | Path) -> Unsent:
        """The same, naming the sweep's folder: one replay there sends every job's spool."""
        return Unsent(self.uri, self.dirs, Path(sweep_dir).resolve())


@contextmanager
def raise_if_unsent() -> Iterator[None]:
    """Around a job: if any run spooled inside, log the one line and raise `Unsent` (from the
    job's own error, if it raised one)."""
    start = len(_written)
    try:
        yield
    except Exception as e:
        dirs = _written[start:]
        if dirs and not write_failed(e):  # a spool that failed is no "data spooled" to say
            unsent = _unsent(dirs)
            log.error("%s", unsent)
            raise unsent from e
        raise
    except BaseException as e:  # Ctrl-C: say where the data is, then stop as asked
        if _written[start:]:
            log.error("%s", _unsent(_written[start:]))
            e.spooled = list(_written[start:])  # type: ignore[attr-defined]  # its last line
        raise
    dirs = _written[start:]
    if dirs:
        unsent = _unsent(dirs)
        log.error("%s", unsent)
        raise unsent


def _unsent(dirs: list[Path]) -> Unsent:
    uri = json.loads(Path(dirs[0], EVENTS).read_text().splitlines()[0])["uri"]
    return Unsent(uri, list(dirs))


# --- the spool ------------------------------------------------------------------------------


def placeholder_id() -> str:
    return PLACEHOLDER + uuid.uuid4().hex


class Spool:
    """One run's spool folder: `events.jsonl` (appended, flushed and synced per event) and
    `artifacts/` (the run's artifact tree, as it would be in the store)."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.events = root / EVENTS

    @classmethod
    def create(cls, output_dir: str | Path, **run: Any) -> Spool:
        """A new spool folder under `output_dir`/unsent/ whose first event says how to find or
        re-create the run: `run` holds uri, run_id, placeholder, run_name, experiment_id,
        experiment_name, tags, start_time and reason (the `run` event's fields)."""
        root = Path(output_dir or ".").resolve() / "unsent" / run["run_id"]
        with _writing(root):
            root.mkdir(parents=True, exist_ok=True)
        spool = cls(root)
        keys = ("uri", "run_id", "placeholder", "run_name", "experiment_id", "experiment_name")
        head = {k: run[k] for k in (*keys, "tags", "start_time", "reason")}
        spool.write("run", **head, spooled_at=int(time.time() * 1000))
        _written.append(root)
        return spool

    def write(self, event: str, **data: Any) -> None:
        # NaN / ±Infinity: Python's JSON reads them back
        with _writing(self.events), self.events.open("a") as f:
            f.write(json.dumps({"event": event, **data}) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def params(self, params: dict[str, str]) -> None:
        self.write("params", params=params)

    def tags(self, tags: dict[str, str]) -> None:
        self.write("tags", tags=tags)

    def metrics(self, metrics: list[Any]) -> None:
        """MLflow `Metric`s as `[key, value, timestamp, step]`."""
        self.write("metrics", metrics=[[m.key, m.value, m.timestamp, m.step] for m in metrics])

    def artifact(self, path: str | Path, artifact_path: str | None) -> None:
        """A copy of a file (or folder) the run logs as an artifact under `artifact_path`."""
        src = Path(path)
        rel = Path(artifact_path or ".") / src.name
        dst = self.root / ARTIFACTS / rel
        with _writing(dst):
            dst.parent.mkdir(parents=True, exist_ok=True)
            if src.is_dir():
                shutil.copytree(src, dst, dirs_exist_ok=True)
            else:
                shutil.copyfile(src, dst)
        self.write("artifact", file=rel.as_posix(), artifact_path=artifact_path)

    def text(self, text: str, artifact_file: str) -> None:
        dst = self.root / ARTIFACTS / artifact_file
        with _writing(dst):
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_text(text)
        parent = Path(artifact_file).parent.as_posix()
        self.write("artifact", file=artifact_file, artifact_path=None if parent == "." else parent)

    def model(self, where: Path, step: int, params: dict[str, str], tags: dict[str, str]) -> None:
        """A copy of the saved MLflow model folder the run logs as its logged model."""
        dst = self.root / MODEL
        with _writing(dst):
            shutil.copytree(where, dst, dirs_exist_ok=True)
        self.write("model", step=step, params=params, tags=tags)

    def dataset(self, name: str, digest: str, source: str, profile: str, context: str) -> None:
        self.write(
            "dataset", name=name, digest=digest, source=source, profile=profile, context=context
        )

    def terminated(self, status: str) -> None:
        self.write("status", status=status, end_time=int(time.time() * 1000))


@dataclass
class Spooled:
    """A spool folder read back: what `replay` sends."""

    root: Path
    run: dict[str, Any]
    params: dict[str, str] = field(default_factory=dict)
    tags: dict[str, str] = field(default_factory=dict)
    metrics: list[tuple[str, float, int, int]] = field(default_factory=list)
    artifacts: dict[str, str | None] = field(default_factory=dict)
    """Spooled file (relative to artifacts/) -> its artifact_path; the last write wins."""
    datasets: list[dict[str, str]] = field(default_factory=list)
    model: dict[str, Any] | None = None
    """The logged model's step, params and tags (its files are in MODEL), if one was spooled."""
    status: str | None = None
    end_time: int | None = None
    dropped: int = 0
    """Lines after the last complete record (a torn write): left out, and said."""


def complete_records(text: str) -> tuple[list[dict[str, Any]], int]:
    """The events up to the last complete record, and how many lines after it are dropped: a
    write cut short (a full disk, a kill mid-line) leaves a torn last line, and everything
    from the first line that is not a whole JSON object on is left out, so that what replays is
    always a prefix of what the run logged."""
    lines = [x for x in text.split("\n") if x.strip()]
    out: list[dict[str, Any]] = []
    for i, x in enumerate(lines):
        try:
            e = json.loads(x)
        except ValueError:
            return out, len(lines) - i
        if not isinstance(e, dict) or "event" not in e:
            return out, len(lines) - i
        out.append(e)
    return out, 0


def read(root: str | Path) -> Spooled:
    root = Path(root)
    lines, dropped = complete_records((root / EVENTS).read_text(errors="replace"))
    if not lines or lines[0]["event"] != "run":
        raise ValueError(f"{root / EVENTS} does not start with a run event")
    out = Spooled(root, lines[0], dropped=dropped)
    for e in lines[1:]:
        kind = e["event"]
        if kind == "params":
            out.params.update(e["params"])
        elif kind == "tags":
            out.tags.update(e["tags"])
        elif kind == "metrics":
            out.metrics += [(k, float(v), int(t), int(s)) for k, v, t, s in e["metrics"]]
        elif kind == "artifact":
            out.artifacts.pop(e["file"], None)
            out.artifacts[e["file"]] = e["artifact_path"]
        elif kind == "dataset":
            out.datasets.append({k: v for k, v in e.items() if k != "event"})
        elif kind == "model":
            out.model = {k: v for k, v in e.items() if k != "event"}
        elif kind == "status":
            out.status, out.end_time = e["status"], e["end_time"]
    return out


def find(root: str | Path) -> list[Path]:
    """The spool folders at or under `root`."""
    root = Path(root)
    if (root / EVENTS).is_file():
        return [root]
    return sorted(p.parent for p in root.rglob(EVENTS))
