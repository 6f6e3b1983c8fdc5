"""Runs whose process is gone: found by owner tags (host, pid, pid start time, heartbeat) and
marked KILLED, so no run stays RUNNING after a SIGKILL or an OOM kill.

On this host a run is gone when its pid is not alive or belongs to a later process; a run
from another host when its heartbeat is older than `STALE_SECONDS`.
"""

from __future__ import annotations

import logging
import os
import socket
import time
from typing import Any

from tdrg.tracking.names import (
    TAG_HEARTBEAT,
    TAG_HOST,
    TAG_PID,
    TAG_PID_STARTED,
    TAG_REASON,
    tag_value,
)

log = logging.getLogger(__name__)

HEARTBEAT_SECONDS = 30.0
"""A running job refreshes its heartbeat at most this often (at metric flushes)."""
STALE_SECONDS = 15 * 60.0
"""A run from another host with no heartbeat for this long is taken as gone."""


def _started(pid: int) -> float | None:
    import psutil

    try:
        return round(psutil.Process(pid).create_time(), 2)
    except psutil.Error:
        return None


def owner_tags() -> dict[str, str]:
    """The tags that tie a run to this process."""
    pid = os.getpid()
    return {
        TAG_HOST: socket.gethostname(),
        TAG_PID: str(pid),
        TAG_PID_STARTED: f"{_started(pid) or 0:.2f}",
        TAG_HEARTBEAT: f"{time.time():.0f}",
    }


def gone_reason(tags: dict[str, str], now: float | None = None) -> str | None:
    """Why the process of a RUNNING run with these tags is gone (None: it may be alive)."""
    now = time.time() if now is None else now
    host, pid = tag_value(tags, TAG_HOST), tag_value(tags, TAG_PID)
    if host is None or pid is None:
        return None  # not written by tdrg, or from before these tags: leave it
    if host == socket.gethostname():
        started = _started(int(pid))
        if started is None:
            return f"its process (pid {pid} on {host}) is gone"
        if f"{started:.2f}" != tag_value(tags, TAG_PID_STARTED):
            return f"its process (pid {pid} on {host}) is gone; the pid now belongs to another"
        return None
    beat = float(tag_value(tags, TAG_HEARTBEAT) or 0)
    if now - beat > STALE_SECONDS:
        ago = (now - beat) / 60
        return f"no heartbeat from {host} (pid {pid}) for {ago:.0f} min"
    return None


def reap(client: Any) -> list[tuple[str, str, str]]:
    """Mark every RUNNING run whose process is gone KILLED, with the reason; return them."""
    exps = [e.experiment_id for e in client.search_experiments()]
    if not exps:
        return []
    reaped = []
    token = None
    while True:
        page = client.search_runs(
            exps, filter_string="attributes.status = 'RUNNING'", max_results=1000, page_token=token
        )
        for r in page:
            reason = gone_reason(r.data.tags)
            if reason is None:
                continue
            client.set_tag(r.info.run_id, TAG_REASON, f"KILLED: {reason} (found by tdrg)")
            client.set_terminated(r.info.run_id, "KILLED")
            name = r.data.tags.get("mlflow.runName", r.info.run_id)
            reaped.append((r.info.run_id, name, reason))
            log.warning("run %s marked KILLED: %s", name, reason)
        token = page.token
        if not token:
            return reaped
