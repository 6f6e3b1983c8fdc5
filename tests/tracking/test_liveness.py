"""Which RUNNING runs are gone, against a real store; a finishing group keeps its heartbeats."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tdrg.run import job
from tdrg.tracking import TAG_REASON, liveness
from tests.test_mlflow_contract import config

HERE = socket.gethostname()


def dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_this_process_is_alive() -> None:
    assert liveness.gone_reason(liveness.owner_tags()) is None


def test_a_finished_process_is_gone() -> None:
    tags = {**liveness.owner_tags(), liveness.TAG_PID: str(dead_pid())}
    assert "is gone" in liveness.gone_reason(tags)


def test_a_reused_pid_is_gone() -> None:
    tags = {**liveness.owner_tags(), liveness.TAG_PID_STARTED: "12.00"}
    assert "belongs to another" in liveness.gone_reason(tags)


def test_another_host_is_gone_only_after_its_heartbeat_is_stale() -> None:
    now = time.time()
    tags = {liveness.TAG_HOST: HERE + "-elsewhere", liveness.TAG_PID: "1"}
    fresh = {**tags, liveness.TAG_HEARTBEAT: f"{now - liveness.STALE_SECONDS + 60:.0f}"}
    stale = {**tags, liveness.TAG_HEARTBEAT: f"{now - liveness.STALE_SECONDS - 60:.0f}"}
    assert liveness.gone_reason(fresh, now) is None
    assert "no heartbeat" in liveness.gone_reason(stale, now)


def test_runs_not_written_by_tdrg_are_left_alone() -> None:
    assert liveness.gone_reason({"mlflow.runName": "theirs"}) is None


def test_reap_marks_only_the_gone_runs_killed(tmp_path: Path) -> None:
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.create_experiment("x", artifact_location=str(tmp_path / "artifacts"))
    alive = client.create_run(exp, tags=liveness.owner_tags()).info.run_id
    gone = client.create_run(
        exp, tags={**liveness.owner_tags(), liveness.TAG_PID: str(dead_pid())}
    ).info.run_id
    foreign = client.create_run(exp, tags={"mlflow.runName": "theirs"}).info.run_id
    reaped = liveness.reap(client)
    assert [r[0] for r in reaped] == [gone]
    status = {r: client.get_run(r).info.status for r in (alive, gone, foreign)}
    assert status == {alive: "RUNNING", gone: "KILLED", foreign: "RUNNING"}
    assert "is gone" in client.get_run(gone).data.tags[TAG_REASON]


@pytest.mark.slow
def test_members_waiting_to_be_finished_keep_a_fresh_heartbeat(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A stacked group finishes its members one by one; the heartbeat of those still waiting
    must not stay at the end of training (another host would take them as gone)."""
    monkeypatch.setattr(liveness, "HEARTBEAT_SECONDS", 0.0)
    client = MlflowClient(f"sqlite:///{tmp_path}/mlruns/mlflow.db")
    beats: list[list[float]] = []  # at each member's turn: the stored heartbeat of every member
    started: list[float] = []
    finish = job._finish

    def slow_finish(tr, *args):  # noqa: ANN001, ANN202 - the real _finish, after a look
        runs = client.search_runs([tr.run.info.experiment_id], order_by=["attributes.run_name"])
        beats.append([float(r.data.tags[liveness.TAG_HEARTBEAT]) for r in runs])
        started.append(time.time())
        time.sleep(1.2)  # the tag has one-second resolution
        return finish(tr, *args)

    monkeypatch.setattr(job, "_finish", slow_finish)
    monkeypatch.chdir(tmp_path)
    summaries = job.run(config(tmp_path, "env=gridworld", "trials=3"), None, progress=False)
    assert [s["name"][-2:] for s in summaries] == ["s0", "s1", "s2"]  # finished in name order
    for turn in (1, 2):
        waiting = beats[turn][turn:]  # members turn … 2, not finished yet
        assert min(waiting) >= int(started[turn - 1]) + 1, (turn, beats, started)
