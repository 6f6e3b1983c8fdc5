"""One owner per run: a lease taken atomically in the store, judged without another host's
clock or PID.

Atomic: creating an MLflow experiment under a name the store already holds fails, on SQLite,
PostgreSQL and a tracking server alike. The lease on epoch e of run key K in experiment X is the
experiment `tdrg-lease:X:K:e`, deleted as soon as it is made (hidden from the UI; its name stays
taken), so exactly one process holds each epoch. A run key names a run within its experiment
(the same config in another experiment is another run), so leases are per experiment too. The
holder tags its run with the epoch (`tdrg.process.lease`); the lease passes on by epochs: once
that run has ended, or its holder is judged gone, the next claimant takes e + 1.

Gone: on this machine (same host name, boot and PID namespace: `liveness.machine_id`) the
holder's pid and its start time say at once; from elsewhere the run's heartbeat counter must
stand still while this process watches it, by its own monotonic clock, for `WATCH_BEATS`
heartbeats. No wall clock of another host is read.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from tdrg.tracking import liveness
from tdrg.tracking.names import TAG_HOST, TAG_LEASE, TAG_PID, TAG_REASON, tag_value

WATCH_BEATS = 2.5
"""A remote holder is gone when its heartbeat counter has not moved for this many beats."""


class RunBusy(RuntimeError):
    """Another live process trains this run: nothing was started (one line)."""


def lease_name(experiment_id: str, key: str, epoch: int) -> str:
    return f"tdrg-lease:{experiment_id}:{key}:{epoch}"


def _take(client: Any, experiment_id: str, key: str, epoch: int) -> bool:
    """Create the epoch's lease experiment: True for the one process that made it."""
    from mlflow.exceptions import MlflowException

    try:
        exp = client.create_experiment(lease_name(experiment_id, key, epoch))
    except MlflowException as e:
        if "already exists" in str(e) or getattr(e, "error_code", "").endswith("ALREADY_EXISTS"):
            return False
        raise
    client.delete_experiment(exp)  # out of the UI's list; the name stays taken
    return True


def _epoch(run: Any) -> int | None:
    v = run.data.tags.get(TAG_LEASE) if run is not None else None
    return int(v) if v is not None and str(v).isdigit() else None


def describe(run: Any) -> str:
    """`pid P on host H since T` for a run's owner (T from the run's own start time)."""
    tags = run.data.tags
    started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(run.info.start_time / 1000))
    return f"pid {tag_value(tags, TAG_PID)} on host {tag_value(tags, TAG_HOST)} since {started}"


def claim(
    client: Any,
    experiment_id: str,
    key: str,
    find: Callable[[], Any],
    name: str,
    watch_seconds: float | None = None,
) -> int:
    """Take the lease of run key `key` in experiment `experiment_id`; return its epoch, or raise
    RunBusy if a live process holds it.

    `find` returns the newest run with this key (or None). A holder found gone has its run
    marked KILLED with the reason first, so the claimant resumes it."""
    watch = liveness.heartbeat_seconds() * WATCH_BEATS if watch_seconds is None else watch_seconds
    run = find()
    held = _epoch(run)
    epoch = 0 if held is None else held if run.info.status == "RUNNING" else held + 1
    while True:
        if _take(client, experiment_id, key, epoch):
            return epoch
        run = find()
        held = _epoch(run)
        if held is not None and held > epoch:
            epoch = held
            continue
        if held == epoch:
            if run.info.status != "RUNNING":
                epoch += 1  # its holder ended the run: the lease is free
                continue
            why = liveness.judge(client, run, watch)
            if why is None:
                raise RunBusy(f"{name} is being trained by {describe(run)}; not started")
            client.set_tag(run.info.run_id, TAG_REASON, f"KILLED: {why} (found by tdrg)")
            client.set_terminated(run.info.run_id, "KILLED")
            epoch += 1
            continue
        # the holder of `epoch` has not tagged a run yet: starting right now, or died first
        end = time.monotonic() + watch
        while time.monotonic() < end and _epoch(find()) != epoch:
            time.sleep(min(0.5, watch / 10))
        if _epoch(find()) != epoch:
            epoch += 1  # a claim never followed by its run (its process died): abandoned
