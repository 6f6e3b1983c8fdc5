"""One owner per run, through the real CLI: two commands for one run key never both train it,
orphaned workers stop, and another machine's run is judged by its heartbeat, not its clock."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import psutil
import pytest
from mlflow.tracking import MlflowClient

from tdrg.tracking.liveness import HEARTBEAT_ENV
from tdrg.tracking.names import TAG_HOST, TAG_MACHINE
from tests import forkrun
from tests.test_faults import SHORT, SWEPT, checkpoints, start
from tests.test_train_cli import runs_in

BUSY = "tdrg: error: td-s0 is being trained by pid "
POINTS = 4000 // 10 + 1  # SHORT logs the loss every 10 steps, and at step 0


def client_of(cwd: Path) -> MlflowClient:
    return MlflowClient(f"sqlite:///{cwd / 'mlruns' / 'mlflow.db'}")


def loss_steps(cwd: Path, run_id: str) -> list[int]:
    return [m.step for m in client_of(cwd).get_metric_history(run_id, "train/loss")]


def finish(proc: subprocess.Popen[str]) -> tuple[int, str]:
    out, err = proc.communicate(timeout=600)
    return proc.returncode, out + err


def one_trained_the_other_refused(results: list[tuple[int, str]]) -> None:
    codes = sorted(rc for rc, _ in results)
    assert codes == [0, 4], results
    (refused,) = [text for rc, text in results if rc == 4]
    assert BUSY in refused and refused.rstrip().endswith("; not started"), refused[-500:]


def single_clean_run(cwd: Path, points: int = POINTS) -> None:
    (run,) = runs_in(cwd)
    assert run.info.status == "FINISHED"
    steps = loss_steps(cwd, run.info.run_id)
    assert len(steps) == len(set(steps)) == points  # no point twice, none missing


@pytest.mark.slow
def test_two_identical_commands_started_together_train_one_run(tmp_path: Path) -> None:
    procs = [start(tmp_path, *SHORT) for _ in range(2)]
    one_trained_the_other_refused([finish(p) for p in procs])
    single_clean_run(tmp_path)


@pytest.mark.slow
def test_two_reruns_of_a_killed_job_resume_it_once(tmp_path: Path) -> None:
    proc = start(tmp_path, *SHORT)
    checkpoints(1)(tmp_path, proc)
    proc.kill()
    proc.wait(30)
    procs = [start(tmp_path, *SHORT) for _ in range(2)]
    results = [finish(p) for p in procs]
    one_trained_the_other_refused(results)
    assert any("resumed at step" in text for rc, text in results if rc == 0)
    single_clean_run(tmp_path)


@pytest.mark.slow
def test_workers_of_a_killed_sweep_stop_and_the_rerun_resumes_them(tmp_path: Path) -> None:
    proc = start(tmp_path, "-m", "method=td,rg", *SWEPT)
    checkpoints(2)(tmp_path, proc)
    workers = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGKILL)  # the sweep's parent only, as an OOM kill would
    proc.wait(30)
    gone, alive = psutil.wait_procs(workers, timeout=90)
    assert not alive, "orphaned workers went on training"
    assert sorted(r.info.status for r in runs_in(tmp_path)) == ["KILLED", "KILLED"]
    again = forkrun.run("tdrg.train", ["-m", "method=td,rg", *SWEPT], tmp_path)
    assert again.returncode == 0, again.stderr[-2000:]
    runs = runs_in(tmp_path)
    assert sorted(r.info.status for r in runs) == ["FINISHED", "FINISHED"]  # no third run
    for r in runs:
        steps = loss_steps(tmp_path, r.info.run_id)
        assert len(steps) == len(set(steps)) == 12000 // 10 + 1  # SWEPT's points


@pytest.mark.slow
def test_a_run_of_another_machine_is_judged_by_its_heartbeat_not_its_clock(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A live run that looks remote (another host name, another PID namespace) is left RUNNING
    by a reader and refused by a second command while it beats; once its process is dead, a
    command watches its heartbeat stand still, marks it KILLED and resumes it."""
    monkeypatch.setenv(HEARTBEAT_ENV, "0.5")
    args = ["train.steps=30000" if a.startswith("train.steps=") else a for a in SHORT]
    proc = start(tmp_path, *args)
    checkpoints(1)(tmp_path, proc)
    (run,) = runs_in(tmp_path)
    client = client_of(tmp_path)
    client.set_tag(run.info.run_id, TAG_HOST, "elsewhere")
    client.set_tag(run.info.run_id, TAG_MACHINE, "0000/pid:[1]")
    reader = forkrun.run("tdrg.summary", [], tmp_path)
    assert reader.returncode == 0 and client.get_run(run.info.run_id).info.status == "RUNNING"
    second = start(tmp_path, *args)
    rc, text = finish(second)
    assert rc == 4 and "on host elsewhere since" in text, text[-1000:]
    proc.kill()
    proc.wait(30)
    time.sleep(0.2)
    third = start(tmp_path, *args)
    rc, text = finish(third)
    assert rc == 0 and "resumed at step" in text, text[-2000:]
    single_clean_run(tmp_path, 30000 // 10 + 1)
    reason = client.get_run(run.info.run_id).data.tags.get("tdrg.status_reason", "")
    assert reason == ""  # a resumed run that finished has no stale KILLED reason
