"""Runs whose process is gone: found by owner tags (host, machine, pid, pid start time,
heartbeat count) and marked KILLED, so no run stays RUNNING after a SIGKILL or an OOM kill.

On this machine (same host name, boot and PID namespace) a run is gone when its pid is not
alive or belongs to a later process: `reap` marks it at once. A run of another machine (or
container) is judged only by watching its heartbeat counter with this process's own clock
(`watch`, what a command that would train the run does); no other host's clock or pid is
trusted, so a reader such as `tdrg.summary` leaves such runs RUNNING.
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
    TAG_MACHINE,
    TAG_PID,
    TAG_PID_STARTED,
    TAG_REASON,
    tag_value,
)

log = logging.getLogger(__name__)

HEARTBEAT_SECONDS = 30.0
"""A running job counts its heartbeat up at most this often (at metric flushes);
`TDRG_HEARTBEAT_SECONDS` overrides it (tests)."""
HEARTBEAT_ENV = "TDRG_HEARTBEAT_SECONDS"


def heartbeat_seconds() -> float:
    return float(os.environ.get(HEARTBEAT_ENV) or HEARTBEAT_SECONDS)


def _read(path: str) -> str:
    try:
        if path.startswith("/proc/self/ns/"):
            return os.readlink(path)
        with open(path) as f:
            return f.read().strip()
    except OSError:
        return "?"


def machine_id() -> str:
    """This machine's boot and PID namespace: a pid means the same process only where this
    matches (a container shares the host's name but not its pids)."""
    return f"{_read('/proc/sys/kernel/random/boot_id')[:8]}/{_read('/proc/self/ns/pid')}"


def _started(pid: int) -> float | None:
    import psutil

    try:
        return round(psutil.Process(pid).create_time(), 2)
    except psutil.Error:
        return None


def owner_tags() -> dict[str, str]:
    """The tags that tie a run to this process (its heartbeat count starts at 0)."""
    pid = os.getpid()
    return {
        TAG_HOST: socket.gethostname(),
        TAG_MACHINE: machine_id(),
        TAG_PID: str(pid),
        TAG_PID_STARTED: f"{_started(pid) or 0:.2f}",
        TAG_HEARTBEAT: "0",
    }


def local(tags: dict[str, str]) -> bool:
    """The run's process lives on this machine, where its pid can be looked up."""
    if tag_value(tags, TAG_HOST) != socket.gethostname():
        return False
    machine = tags.get(TAG_MACHINE)
    return machine is None or machine == machine_id()  # None: written before the tag


def gone_reason(tags: dict[str, str]) -> str | None:
    """Why the process of a RUNNING run of this machine is gone (None: alive, or the run is
    another machine's: see `watch`)."""
    host, pid = tag_value(tags, TAG_HOST), tag_value(tags, TAG_PID)
    if host is None or pid is None or not local(tags):
        return None  # not written by tdrg, or another machine's: not judged from here
    started = _started(int(pid))
    if started is None:
        return f"its process (pid {pid} on {host}) is gone"
    if f"{started:.2f}" != tag_value(tags, TAG_PID_STARTED):
        return f"its process (pid {pid} on {host}) is gone; the pid now belongs to another"
    return None


def watch(client: Any, run: Any, seconds: float) -> str | None:
    """Watch a run's heartbeat count for `seconds` of this process's clock: None if it moved
    (or the run ended), else why its process is taken as gone."""
    first = run.data.tags.get(TAG_HEARTBEAT)
    end = time.monotonic() + seconds
    while True:
        now = client.get_run(run.info.run_id)
        if now.info.status != "RUNNING" or now.data.tags.get(TAG_HEARTBEAT) != first:
            return None
        if time.monotonic() >= end:
            host, pid = tag_value(run.data.tags, TAG_HOST), tag_value(run.data.tags, TAG_PID)
            return (
                f"no heartbeat from {host} (pid {pid}) in {seconds:.0f} s watched from "
                f"{socket.gethostname()}"
            )
        time.sleep(min(1.0, seconds / 10))


def judge(client: Any, run: Any, seconds: float) -> str | None:
    """Why a RUNNING run's process is gone, None if it is alive: at once on this machine, by
    watching its heartbeat for `seconds` from anywhere else."""
    if local(run.data.tags) and tag_value(run.data.tags, TAG_PID) is not None:
        return gone_reason(run.data.tags)
    return watch(client, run, seconds)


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
