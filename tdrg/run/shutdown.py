"""The last line of a command stopped by a signal: what it did to each run, read back from the
store after the workers are gone (marked KILLED by their job, marked KILLED here, or left
RUNNING and why), and where spooled data waits for a replay."""

from __future__ import annotations

import logging
import os
import signal
from pathlib import Path

from tdrg import handover
from tdrg.tracking import replay, spool
from tdrg.tracking.liveness import gone_reason
from tdrg.tracking.names import TAG_COMMIT, TAG_PID, TAG_REASON, TAG_SWEEP

log = logging.getLogger(__name__)


def stopped_line(signum: int, spooled: list[Path] | None = None) -> str:
    """`tdrg: stopped by SIGTERM: …`: the runs of this command, each as the store has it now."""
    said = _runs_said()
    where = _unsent(spooled)
    tail = f"; run data spooled to {where}; replay with: python -m tdrg.tracking replay {where}"
    return f"tdrg: stopped by {signal.Signals(signum).name}: {said}" + (tail if where else "")


def _runs_said() -> str:
    uri, sweep = handover.get("store_uri"), handover.get("id")
    if not uri or not sweep:
        return "no MLflow run was created"
    try:
        runs = _runs(uri, sweep)
    except Exception as e:  # the store is down: say so, claim nothing
        return f"the runs' status is unknown (store {uri}: {spool.first_line(e)})"
    if not runs:
        return "no MLflow run was created"
    return _describe(runs)


def _runs(uri: str, sweep: str) -> list[tuple[str, str]]:
    """(run name, what became of it) for each run of this command, as the store has them;
    a run whose worker is gone (killed after the grace period) is marked KILLED here."""
    from tdrg.tracking.runs import open_store

    client = open_store(uri, 5.0)
    exps = [e.experiment_id for e in client.search_experiments()]
    runs = client.search_runs(exps, filter_string=f"tags.`{TAG_SWEEP}` = '{sweep}'")
    out = []
    for r in sorted(runs, key=lambda r: r.info.run_name or ""):
        tags, status = r.data.tags, r.info.status
        if TAG_COMMIT not in tags:  # the sweep's parent run (this process): not a job's run
            if status == "RUNNING" and tags.get(TAG_PID) == str(os.getpid()):
                client.set_tag(r.info.run_id, TAG_REASON, "KILLED: the sweep was stopped")
                client.set_terminated(r.info.run_id, "KILLED")
            continue
        if status == "RUNNING" and (why := gone_reason(tags)) is not None:
            client.set_tag(r.info.run_id, TAG_REASON, f"KILLED: {why} (found by tdrg)")
            client.set_terminated(r.info.run_id, "KILLED")
            how = "marked KILLED here, its worker gone (resumes from its last periodic checkpoint)"
        elif status == "RUNNING":
            how = f"left RUNNING (its process {tags.get(TAG_PID, '?')} is still alive)"
        elif status == "KILLED" and "stopped by" in tags.get(TAG_REASON, ""):
            how = "marked KILLED (checkpointed)"
        else:
            how = status
        out.append((r.info.run_name or r.info.run_id, how))
    return out


def _describe(runs: list[tuple[str, str]]) -> str:
    groups: dict[str, list[str]] = {}
    for name, how in runs:
        groups.setdefault(how, []).append(name)
    said = "; ".join(f"{k}: {', '.join(v)}" for k, v in groups.items())
    resumable = any("KILLED" in how for _, how in runs)
    return said + ("; run the same command again to resume them" if resumable else "")


def _unsent(spooled: list[Path] | None) -> Path | None:
    """Spool folders of this command not replayed yet: one folder to replay them from."""
    root = handover.get("output_root")
    dirs = list(spooled or [])
    if root and Path(root).is_dir():
        dirs += spool.find(root)
    dirs = sorted({d.resolve() for d in dirs if not (d / replay.REPLAYED).exists()})
    if not dirs:
        return None
    return dirs[0] if len(dirs) == 1 else Path(root).resolve() if root else dirs[0].parent


def mark_worker_runs(pid: int, reason: str, stopped: bool = False) -> list[str]:
    """Mark KILLED, with `reason`, the RUNNING runs the dead worker `pid` had open; their
    names (none when the store is not known or not reachable). A worker that `stopped` itself
    after a signal closed its runs KILLED already: those are named too (and any it left
    RUNNING marked)."""
    import socket

    from tdrg.tracking.names import TAG_HOST
    from tdrg.tracking.runs import open_store

    uri = handover.get("store_uri")
    if not uri:
        return []
    statuses = ("RUNNING", "KILLED") if stopped else ("RUNNING",)
    try:
        client = open_store(uri, 5.0)
        exps = [e.experiment_id for e in client.search_experiments()]
        runs = [  # MLflow's search takes one status per filter
            r
            for st in statuses
            for r in client.search_runs(
                exps, filter_string=f"attributes.status = '{st}' and tags.`{TAG_PID}` = '{pid}'"
            )
        ]
        names = []
        for r in runs:
            if r.data.tags.get(TAG_HOST) != socket.gethostname():
                continue
            if stopped and r.info.status == "KILLED":
                if not r.data.tags.get(TAG_REASON, "").startswith("Interrupted: stopped by"):
                    continue  # KILLED by some earlier command, not by this stop
            else:
                client.set_tag(r.info.run_id, TAG_REASON, f"KILLED: {reason}")
                client.set_terminated(r.info.run_id, "KILLED")
            names.append(r.info.run_name or r.info.run_id)
        return sorted(names)
    except Exception as e:  # the next command's store check marks them
        log.warning("runs of dead worker %d not marked KILLED: %s", pid, spool.first_line(e))
        return []
