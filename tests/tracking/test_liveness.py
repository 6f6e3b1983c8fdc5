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


def test_another_machine_is_never_judged_by_its_clock_or_pid() -> None:
    """A run of another host, or of a container on this host (same name, another PID
    namespace), is not judged from its tags: its pid means nothing here, its clock may lag."""
    other_host = {**liveness.owner_tags(), liveness.TAG_HOST: HERE + "-elsewhere"}
    container = {
        **liveness.owner_tags(),
        liveness.TAG_MACHINE: "b00t1d/pid:[1]",
        "tdrg.process.pid": "1",
    }
    for tags in (other_host, container):
        tags = {**tags, liveness.TAG_PID: str(dead_pid())}
        assert not liveness.local(tags) and liveness.gone_reason(tags) is None


def test_watch_takes_a_still_heartbeat_as_gone_and_a_moving_one_as_alive(tmp_path: Path) -> None:
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.create_experiment("x", artifact_location=str(tmp_path / "artifacts"))
    tags = {**liveness.owner_tags(), liveness.TAG_HOST: HERE + "-elsewhere"}
    run = client.create_run(exp, tags=tags)
    t0 = time.monotonic()
    why = liveness.watch(client, run, 0.6)
    assert "no heartbeat from" in why and time.monotonic() - t0 >= 0.6
    client.set_tag(run.info.run_id, liveness.TAG_HEARTBEAT, "1")  # it beat after we looked
    assert liveness.watch(client, run, 5.0) is None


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
    monkeypatch.setenv(liveness.HEARTBEAT_ENV, "0.000001")
    client = MlflowClient(f"sqlite:///{tmp_path}/mlruns/mlflow.db")
    beats: list[list[int]] = []  # at each member's turn: the stored heartbeat of every member
    finish = job._finish

    def slow_finish(trial, *args):  # noqa: ANN001, ANN202 - the real _finish, after a look
        exp = trial.run.run.info.experiment_id
        runs = client.search_runs([exp], order_by=["attributes.run_name"])
        beats.append([int(r.data.tags[liveness.TAG_HEARTBEAT]) for r in runs])
        return finish(trial, *args)

    monkeypatch.setattr(job, "_finish", slow_finish)
    monkeypatch.chdir(tmp_path)
    summaries = job.run(config(tmp_path, "env=gridworld", "trials=3"), None, progress=False)
    assert [s["name"][-2:] for s in summaries] == ["s0", "s1", "s2"]  # finished in name order
    for turn in (1, 2):  # members turn … 2, not finished yet, beat again at every turn
        assert all(
            b > a for a, b in zip(beats[turn - 1][turn:], beats[turn][turn:], strict=True)
        ), beats
