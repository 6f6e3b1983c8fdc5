"""Replay of spooled runs: `python -m tdrg.tracking replay DIR [--uri URI] [--force]`.

Sends each spool folder (tdrg/tracking/spool.py) to the store: the run is found again or
created once, params and tags already there are kept, a metric point whose (key, step) the
run already has is not sent again, so a replay can be repeated or interrupted safely; and a
run the store holds FINISHED (a rerun resumed and ended it) stays FINISHED. A resumed run
takes in its own spool first (`take_in`). See docs/server.md.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tdrg.tracking import models
from tdrg.tracking.names import METRIC_BATCH, PARAM_BATCH, TAG_REASON, TAG_SPOOLED, TrackingError
from tdrg.tracking.runs import experiment_id, open_store
from tdrg.tracking.spool import ARTIFACTS, EVENTS, MODEL, PLACEHOLDER, Spooled, find, read

REPLAYED = "replayed.json"
"""Written into a spool folder once its replay succeeded; a later replay skips the folder."""
CREATED = "created.json"
"""The id of the run a replay created for a placeholder, so an interrupted replay reuses it."""

log = logging.getLogger(__name__)


@dataclass
class Replayed:
    root: Path
    run_id: str
    run_name: str
    created: bool = False
    params: int = 0
    params_present: int = 0
    params_conflicting: int = 0
    tags: int = 0
    metrics: int = 0
    metrics_present: int = 0
    artifacts: int = 0
    datasets: int = 0
    model: str = ""
    """The id of the logged model the replay sent ("" if the spool held none)."""
    status: str = ""
    dropped: int = 0
    """Torn lines at the spool's end, left out (spool.complete_records)."""
    skipped: bool = False
    kept: bool = False
    """The store's status was kept (FINISHED there: a replay never moves a run backwards)."""

    def line(self) -> str:
        if self.skipped:
            return f"{self.run_name} ({self.run_id}): already replayed ({self.root / REPLAYED})"
        how = "created" if self.created else "existing run"
        differ = self.params_conflicting
        conflict = f", {differ} differing (the store's kept)" if differ else ""
        return (
            f"{self.run_name} ({self.run_id}, {how}): {self.params} params sent "
            f"({self.params_present} already there{conflict}), {self.tags} tags, "
            f"{self.metrics} metric points sent ({self.metrics_present} already there), "
            f"{self.artifacts} artifact files, {self.datasets} datasets, "
            + (f"logged model {self.model}, " if self.model else "")
            + f"status {self.status}"
            + (" (the store's, kept)" if self.kept else "")
            + (
                f"; {self.dropped} torn line(s) after the last complete record dropped"
                if self.dropped
                else ""
            )
        )


def replay_one(root: Path, client: Any, force: bool = False) -> Replayed:
    """Send one spool folder's run to `client`'s store; idempotent (see module docs)."""
    sp = read(root)
    meta = sp.run
    done = root / REPLAYED
    if done.exists() and not force:
        prev = json.loads(done.read_text())
        return Replayed(root, prev.get("run_id", meta["run_id"]), meta["run_name"], skipped=True)
    run, created = _target_run(root, client, meta)
    out = _send_data(client, run, sp, created)
    _close(client, run, sp, out)
    done.write_text(json.dumps({**out.__dict__, "root": str(root), "uri": client.tracking_uri}))
    return out


def take_in(root: Path, client: Any, run_id: str) -> Replayed | None:
    """Send the spool at `root` into the KILLED run `run_id` that is about to resume, without
    closing it: what the run logged while its server was gone joins what the store has, and a
    later replay of the folder finds it done. None if the folder is gone or already sent."""
    if not (root / EVENTS).is_file() or (root / REPLAYED).exists():
        return None
    sp = read(root)
    out = _send_data(client, client.get_run(run_id), sp, False)
    out.status = "taken in by the resumed run"
    (root / REPLAYED).write_text(json.dumps({**out.__dict__, "root": str(root)}))
    return out


def _send_data(client: Any, run: Any, sp: Spooled, created: bool) -> Replayed:
    """Everything of the spool but its status: params, tags, metrics, artifacts, datasets."""
    run_id = run.info.run_id
    out = Replayed(sp.root, run_id, sp.run["run_name"], created=created, dropped=sp.dropped)
    _send_params(client, run, sp, out)
    _send_tags(client, run, sp, out)
    _send_metrics(client, run_id, sp, out)
    for rel, artifact_path in sp.artifacts.items():
        client.log_artifact(run_id, str(sp.root / ARTIFACTS / rel), artifact_path)
        out.artifacts += 1
    _send_datasets(client, run_id, sp, out)
    if sp.model is not None:
        _send_model(client, run, sp, out)
    return out


def _send_model(client: Any, run: Any, sp: Spooled, out: Replayed) -> None:
    """The spooled logged model, with the run's metrics at its step linked to it (as a live
    run links them)."""
    from mlflow.entities import Metric

    m, run_id = sp.model or {}, run.info.run_id
    model_id = models.log(
        client, run_id, run.info.experiment_id, sp.root / MODEL, m["step"], m["params"], m["tags"]
    )
    finals = [  # the time/ ones are logged after the model, so a live run does not link them
        Metric(k, v, t, s) for k, v, t, s in sp.metrics if s == m["step"] and k[:5] != "time/"
    ]
    models.link_metrics(client, run_id, model_id, finals)
    out.model = model_id


def _close(client: Any, run: Any, sp: Spooled, out: Replayed) -> None:
    """The spool's final status, unless the store's run is FINISHED (a rerun ended it) or
    already ended while the spool has none (a killed job: KILLED stays resumable)."""
    run_id, now = run.info.run_id, run.info.status
    status, end_time = sp.status, sp.end_time
    if now == "FINISHED" or (status is None and now in ("KILLED", "FAILED")):
        out.status, out.kept = now, True
        return
    if status is None:  # the job died before it could close the run
        status, end_time = "FAILED", None
        reason = "the job ended before closing the run (its spool has no final status)"
        client.set_tag(run_id, TAG_REASON, reason)
    client.set_terminated(run_id, status, end_time)
    out.status = status


def _target_run(root: Path, client: Any, meta: dict[str, Any]) -> tuple[Any, bool]:
    """The store's run for this spool (found by id, or the one an earlier replay created),
    or a new one in its experiment; and whether it was created now."""
    from mlflow.exceptions import MlflowException

    run_id = meta["run_id"]
    if (root / CREATED).exists():
        run_id = json.loads((root / CREATED).read_text())["run_id"]
    if not run_id.startswith(PLACEHOLDER):
        try:
            return client.get_run(run_id), False
        except MlflowException as e:
            if e.error_code != "RESOURCE_DOES_NOT_EXIST":
                raise
    # the server never got the run (or it is another server): re-create it
    exp = None
    if meta.get("experiment_id"):
        try:
            exp = client.get_experiment(meta["experiment_id"])
        except MlflowException:
            exp = None
        if exp is not None and meta.get("experiment_name"):
            exp = exp if exp.name == meta["experiment_name"] else None
    if exp is not None:
        exp_id = exp.experiment_id
    else:
        exp_id = experiment_id(client, meta["experiment_name"] or "Default", None)
    run = client.create_run(
        exp_id, start_time=meta.get("start_time"), tags=meta["tags"], run_name=meta["run_name"]
    )
    (root / CREATED).write_text(json.dumps({"run_id": run.info.run_id}))
    return run, True


def _send_params(client: Any, run: Any, sp: Spooled, out: Replayed) -> None:
    """Params the run lacks; one already there is kept (a differing one is counted, warned)."""
    from mlflow.entities import Param

    run_id, have = run.info.run_id, run.data.params
    new = {}
    for k, v in sp.params.items():
        if k not in have:
            new[k] = v
        elif have[k] == v:
            out.params_present += 1
        else:
            out.params_conflicting += 1
            log.warning("run %s: param %s is %r in the store, %r spooled", run_id, k, have[k], v)
    items = [Param(k, v) for k, v in sorted(new.items())]
    for i in range(0, len(items), PARAM_BATCH):
        client.log_batch(run_id, params=items[i : i + PARAM_BATCH])
    out.params = len(items)


def _send_tags(client: Any, run: Any, sp: Spooled, out: Replayed) -> None:
    """The spooled tags, and `tdrg.spooled`: why, and from where. A run that has ended in the
    store since keeps its own status reason (the spool's would be stale)."""
    from mlflow.entities import RunTag

    run_id = run.info.run_id
    tags = {**sp.tags, TAG_SPOOLED: f"{sp.run['reason']}; replayed from {sp.root}"}
    if run.info.status != "RUNNING":
        tags.pop(TAG_REASON, None)
    titems = [RunTag(k, v) for k, v in tags.items()]
    for i in range(0, len(titems), PARAM_BATCH):
        client.log_batch(run_id, tags=titems[i : i + PARAM_BATCH])
    out.tags = len(sp.tags)


def _send_metrics(client: Any, run_id: str, sp: Spooled, out: Replayed) -> None:
    """Metric points the store does not have yet: by (key, step), as a resumed run skips the
    points it has (a point re-logged after a resume has another timestamp, the same value)."""
    from mlflow.entities import Metric

    by_key: dict[str, list[tuple[str, float, int, int]]] = {}
    for m in sp.metrics:
        by_key.setdefault(m[0], []).append(m)
    send: list[Any] = []
    for key, points in by_key.items():
        known = {h.step for h in client.get_metric_history(run_id, key)}
        for _, value, ts, step in points:
            if step in known:
                out.metrics_present += 1
            else:
                known.add(step)
                send.append(Metric(key, value, ts, step))
    for i in range(0, len(send), METRIC_BATCH):
        client.log_batch(run_id, metrics=send[i : i + METRIC_BATCH])
    out.metrics = len(send)


def _send_datasets(client: Any, run_id: str, sp: Spooled, out: Replayed) -> None:
    """Dataset inputs the run does not have yet (by name and digest)."""
    from mlflow.entities import Dataset, DatasetInput, InputTag

    inputs = client.get_run(run_id).inputs
    logged = inputs.dataset_inputs if inputs else []
    present = {(d.dataset.name, d.dataset.digest) for d in logged}
    for d in sp.datasets:
        if (d["name"], d["digest"]) in present:
            continue
        ds = Dataset(d["name"], d["digest"], "tdrg", d["source"], profile=d["profile"])
        tag = InputTag("mlflow.data.context", d["context"])
        client.log_inputs(run_id, datasets=[DatasetInput(ds, [tag])])
        out.datasets += 1


def replay(root: str | Path, uri: str | None = None, force: bool = False) -> list[Replayed]:
    """Replay every spool folder at or under `root` (to `uri`, or each one's own server)."""
    dirs = find(root)
    if not dirs:
        raise FileNotFoundError(f"no spooled runs ({EVENTS}) at or under {root}")
    clients: dict[str, Any] = {}
    out = []
    for d in dirs:
        target = uri or read(d).run["uri"]
        if target not in clients:
            clients[target] = open_store(target)
        out.append(replay_one(d, clients[target], force))
    return out


def main(argv: list[str] | None = None) -> int:
    """`python -m tdrg.tracking replay DIR [--uri URI] [--force]`."""
    p = argparse.ArgumentParser(prog="python -m tdrg.tracking", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("replay", help="send spooled runs (a spool folder, or all under DIR)")
    r.add_argument("dir", type=Path)
    r.add_argument("--uri", help="tracking URI to send to (default: each run's own server)")
    r.add_argument(
        "--force", action="store_true", help="replay folders already replayed (still no duplicates)"
    )
    args = p.parse_args(argv)
    os.environ.setdefault("MLFLOW_SUPPRESS_PRINTING_URL_TO_STDOUT", "true")  # one line a run
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        results = replay(args.dir, args.uri, args.force)
    except (TrackingError, FileNotFoundError) as e:
        print(f"tdrg: error: {e}", file=sys.stderr)
        return 2
    for res in results:
        print(res.line())
    return 0
