"""A Hydra sweep as an MLflow parent run: its jobs' runs are its children
(`mlflow.parentRunId`), so the runs table can collapse a sweep; the parent holds the sweep's
overrides and, at the end, how many runs it made and how they ended."""

from __future__ import annotations

import logging
import os
from typing import Any

from tdrg import handover
from tdrg.tracking.names import (
    TAG_NOTE,
    TAG_PARENT,
    TAG_SWEEP,
    TAG_USER,
    current_user,
)

STATUSES = ("FINISHED", "FAILED", "KILLED", "RUNNING")
log = logging.getLogger(__name__)
_open: list[tuple[Any, str]] = []
"""(client, run id) of the parent runs this process started and has not ended."""
os.register_at_fork(after_in_child=_open.clear)  # a forked worker started none of them


def parent_tags() -> dict[str, str]:
    """The tag a job's run gets inside a sweep: its parent (none outside a sweep)."""
    parent = handover.get("parent_run")
    return {TAG_PARENT: parent} if parent else {}


def start(client: Any, experiment_id: str, sweep: str, overrides: list[str], swept: dict) -> str:
    """Create the sweep's parent run (RUNNING) and export its id to the sweep's jobs."""
    from tdrg.tracking import liveness

    what = " ".join(overrides) or "(no overrides)"
    tags = {
        TAG_SWEEP: sweep,
        TAG_USER: current_user(),
        TAG_NOTE: f"Hydra sweep {sweep}: `{what}`; its jobs' runs are nested under it.",
        "mlflow.source.name": "tdrg.train -m",
        **liveness.owner_tags(),  # a killed sweep's parent is found and marked KILLED
    }
    run = client.create_run(experiment_id, run_name=sweep, tags=tags)
    rid = run.info.run_id
    client.log_param(rid, "overrides", what[:6000])
    for key, values in sorted(swept.items()):
        client.log_param(rid, f"sweep.{key}", str(values)[:6000])
    handover.put(parent_run=rid)
    _open.append((client, rid))
    return rid


def end(client: Any, run_id: str) -> dict[str, int]:
    """Log how many child runs the sweep made and how they ended; the parent ends as its
    children did: KILLED if one was, else FAILED if one failed, else FINISHED."""
    parent = client.get_run(run_id)
    sweep = parent.data.tags.get(TAG_SWEEP, "")
    exps = [e.experiment_id for e in client.search_experiments()]
    runs = client.search_runs(exps, f"tags.`{TAG_SWEEP}` = '{sweep}'", max_results=50000)
    children = [r for r in runs if r.data.tags.get(TAG_PARENT) == run_id]
    counts = {"runs": len(children)}
    for status in STATUSES:
        counts[status.lower()] = sum(r.info.status == status for r in children)
    for k, n in counts.items():
        client.log_metric(run_id, f"sweep/{k}", n)
    status = "KILLED" if counts["killed"] else "FAILED" if counts["failed"] else "FINISHED"
    client.set_terminated(run_id, status)
    _open[:] = [o for o in _open if o[1] != run_id]
    return counts


def end_open() -> None:
    """End the parent runs this process started and has not ended (a sweep that stopped on a
    job's failure never reaches Hydra's end-of-sweep callback), as their children ended."""
    for client, rid in list(_open):
        try:
            end(client, rid)
        except Exception as e:  # the store went away: the runs themselves are recorded
            log.warning("sweep parent run %s not closed: %s", rid, e)
