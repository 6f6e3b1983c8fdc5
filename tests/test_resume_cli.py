"""Killed jobs through the real CLI: SIGKILL then rerun resumes one run to the same numbers;
SIGTERM to a sweep's parent stops every process and leaves its runs KILLED, and the rerun
resumes them to the numbers of a sweep never stopped."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time
from pathlib import Path

import psutil
import pytest
from mlflow.tracking import MlflowClient

from tests import forkrun
from tests.test_faults import SHORT, SWEPT, start
from tests.test_train_cli import cli, runs_in


def wait_for_checkpoints(
    cwd: Path, n: int, proc: subprocess.Popen[str], timeout: float = 300
) -> None:
    end = time.monotonic() + timeout
    while len(list((cwd / "ck").glob("*.pt"))) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, "no checkpoint written in time"
        time.sleep(0.2)
    time.sleep(1.0)  # a little past the first checkpoint: mid-run


def histories(client: MlflowClient, run) -> dict[str, list[tuple[int, float]]]:
    """Every metric's points (NaN as a string so that equal histories compare equal)."""
    out = {}
    for key in run.data.metrics:
        if key.endswith("_seconds") or key.startswith("system/"):
            continue  # wall times, and the process's machine samples, differ between any two runs
        pts = client.get_metric_history(run.info.run_id, key)
        out[key] = sorted((m.step, "nan" if math.isnan(m.value) else m.value) for m in pts)
    return out


def artifacts(client: MlflowClient, run_id: str, path: str | None = None) -> set[str]:
    found = set()
    for f in client.list_artifacts(run_id, path):
        found |= artifacts(client, run_id, f.path) if f.is_dir else {f.path}
    return found


def client_of(cwd: Path) -> MlflowClient:
    return MlflowClient(f"sqlite:///{cwd / 'mlruns' / 'mlflow.db'}")


@pytest.mark.slow
def test_sigkill_then_rerun_resumes_the_same_run_to_the_same_numbers(tmp_path: Path) -> None:
    ref_dir, dir_ = tmp_path / "ref", tmp_path / "killed"
    ref_dir.mkdir(), dir_.mkdir()
    out = cli(ref_dir, *SHORT)
    assert out.returncode == 0, out.stderr[-2000:]

    proc = start(dir_, *SHORT)
    wait_for_checkpoints(dir_, 1, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    (left,) = runs_in(dir_)
    assert left.info.status == "RUNNING"  # what a SIGKILL leaves; the next command finds it

    summary = forkrun.run("tdrg.summary", [], dir_)
    assert summary.returncode == 0 and " KILLED " in summary.stdout, summary.stdout
    killed = client_of(dir_).get_run(left.info.run_id)
    assert killed.info.status == "KILLED"
    assert "process (pid" in killed.data.tags["tdrg.status_reason"]

    again = cli(dir_, *SHORT)
    assert again.returncode == 0, again.stderr[-2000:]
    assert "resumed at step" in again.stdout + again.stderr
    (run,) = runs_in(dir_)  # one MLflow run, not a second beside the killed one
    (ref,) = runs_in(ref_dir)
    assert run.info.run_id == left.info.run_id and run.info.status == "FINISHED"
    assert int(run.data.tags["tdrg.resumed_from_step"]) > 0
    # the training seconds of both segments (the checkpoint carries the first one's): never
    # the last segment's wall time less every segment's evaluation (-1.1 s before)
    assert run.data.metrics["time/train_seconds"] > 0
    assert histories(client_of(dir_), run) == histories(client_of(ref_dir), ref)
    assert artifacts(client_of(dir_), run.info.run_id) == artifacts(
        client_of(ref_dir), ref.info.run_id
    )
    assert not list((dir_ / "ck").glob("*.pt")), "a finished group keeps no checkpoint"

    kept = cli(dir_, *SHORT)  # a third time: FINISHED runs are kept, nothing retrains
    assert kept.returncode == 0 and "already FINISHED" in kept.stdout + kept.stderr
    assert len(runs_in(dir_)) == 1


@pytest.mark.slow
def test_sigterm_to_a_sweep_stops_every_process_and_its_runs_resume(tmp_path: Path) -> None:
    args = ["-m", "method=td,rg", *SWEPT]
    proc = start(tmp_path, *args)
    wait_for_checkpoints(tmp_path, 2, proc)
    family = psutil.Process(proc.pid).children(recursive=True)
    assert len(family) >= 2  # the joblib workers (and their resource trackers)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    stopped = time.monotonic() - t0
    assert proc.returncode == 128 + signal.SIGTERM
    assert stopped < 25, f"took {stopped:.1f} s to stop"
    assert "Traceback" not in err, err[-3000:]
    assert err.strip().splitlines()[-1].startswith("tdrg: stopped by SIGTERM")
    time.sleep(1.0)
    alive = [p for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    assert not alive, [p.cmdline() for p in alive]
    runs = runs_in(tmp_path)
    assert sorted(r.info.status for r in runs) == ["KILLED", "KILLED"]
    assert all("SIGTERM" in r.data.tags["tdrg.status_reason"] for r in runs)

    again = cli(tmp_path, *args)
    assert again.returncode == 0, again.stderr[-2000:]
    after = runs_in(tmp_path)
    assert sorted(r.info.run_id for r in after) == sorted(r.info.run_id for r in runs)
    assert all(r.info.status == "FINISHED" for r in after)
    assert os.path.isdir(tmp_path / "ck") and not list((tmp_path / "ck").glob("*.pt"))

    ref_dir = tmp_path / "ref"  # the same sweep, never stopped
    ref_dir.mkdir()
    ref = cli(ref_dir, *args)
    assert ref.returncode == 0, ref.stderr[-2000:]
    by_name = {r.info.run_name: r for r in runs_in(ref_dir)}
    for r in after:
        assert histories(client_of(tmp_path), r) == histories(
            client_of(ref_dir), by_name[r.info.run_name]
        ), r.info.run_name
