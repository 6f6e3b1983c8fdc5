"""End to end through the real CLI: Hydra sweeps, launchers, MLflow runs, bad input."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tests import forkrun

TINY = ["train.steps=20", "train.hidden=[8,8]", "train.log_every=5", "train.progress=false"]


def cli(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """`python -m tdrg.train ARGS` in `cwd`, a process of its own (tests/forkrun.py)."""
    return forkrun.run("tdrg.train", list(args), cwd, timeout=600)


def runs_in(cwd: Path, parents: bool = False) -> list:
    """The jobs' runs in `cwd`'s store (with `parents`, the sweeps' parent runs too)."""
    db = cwd / "mlruns" / "mlflow.db"
    if not db.exists():
        return []
    client = MlflowClient(f"sqlite:///{db}")
    exps = client.search_experiments()
    runs = client.search_runs([e.experiment_id for e in exps]) if exps else []
    return runs if parents else [r for r in runs if "tdrg.git_commit" in r.data.tags]


@pytest.mark.slow
def test_cartpole_sweep_leaves_one_finished_run_per_job(tmp_path: Path) -> None:
    out = cli(tmp_path, "-m", "env=cartpole", "method=td,rg", "seed=range(2)", *TINY)
    assert out.returncode == 0, out.stderr[-3000:]
    runs = runs_in(tmp_path)
    assert sorted(r.info.run_name for r in runs) == [
        "rg-s0",
        "rg-s1",
        "td-s0",
        "td-s1",
    ]
    jobs = {r.info.run_id for r in runs}
    (parent,) = [r for r in runs_in(tmp_path, parents=True) if r.info.run_id not in jobs]
    assert {r.data.tags["mlflow.parentRunId"] for r in runs} == {parent.info.run_id}
    assert parent.info.status == "FINISHED" and parent.data.metrics["sweep/finished"] == 4
    assert "method=td,rg" in parent.data.params["overrides"]
    assert {r.info.status for r in runs} == {"FINISHED"}
    assert {r.data.params["data.size"] for r in runs} == {"2184"}
    fp = {
        (r.data.params["method.name"], r.data.params["seed"]): r.data.params["init_fingerprint"]
        for r in runs
    }
    assert fp["td", "0"] == fp["rg", "0"] != fp["td", "1"] == fp["rg", "1"]
    assert len({r.data.tags["tdrg.sweep"] for r in runs}) == 1
    pids = {r.data.tags["tdrg.process.pid"] for r in runs}
    assert len(pids) <= (os.cpu_count() or 1) < 4  # a worker takes job after job
    assert all(
        len(
            MlflowClient(f"sqlite:///{tmp_path}/mlruns/mlflow.db").get_metric_history(
                r.info.run_id, "train/loss"
            )
        )
        == 5
        for r in runs
    )
    assert any((tmp_path / "multirun").iterdir())
    client = MlflowClient(f"sqlite:///{tmp_path}/mlruns/mlflow.db")
    assert "config.yaml" in {f.path for f in client.list_artifacts(runs[0].info.run_id)}
    logged = client.search_logged_models([runs[0].info.experiment_id])
    assert sorted(m.source_run_id for m in logged) == sorted(r.info.run_id for r in runs)


@pytest.mark.parametrize(
    ("args", "reason"),
    [
        (["env=nope"], "Could not find 'env/nope'"),
        (["scale=mid"], "no mid preset for offline gridworld"),
        (["gamma=1.0"], "gamma must be in [0, 1), got 1.0"),
        (["train.steps=-3"], "train.steps must be positive, got -3"),
        (["method=residual", "method.phi=2"], "method.phi must be in [0, 1], got 2.0"),
        (["-m", "seed=0", "gamma=1.5"], "gamma must be in [0, 1), got 1.5"),
    ],
)
def test_bad_input_exits_non_zero_with_one_line_and_no_finished_run(
    tmp_path: Path, args: list[str], reason: str
) -> None:
    flags = [a for a in args if a.startswith("-")]
    out = cli(tmp_path, *flags, *TINY, *[a for a in args if a not in flags])
    assert out.returncode != 0
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("tdrg: error: ") and reason in last
    assert "Traceback" not in out.stderr
    assert not [r for r in runs_in(tmp_path) if r.info.status == "FINISHED"]
    if "-m" not in flags:  # a single run's values are checked before the store opens
        assert not (tmp_path / "mlruns").exists()


def test_unreachable_tracking_server_is_one_line(tmp_path: Path) -> None:
    out = cli(tmp_path, "tracking.uri=http://127.0.0.1:9", *TINY)
    assert out.returncode != 0
    assert out.stderr.strip().splitlines()[-1].startswith("tdrg: error: tracking server")


@pytest.mark.slow
def test_failing_job_is_marked_failed_and_the_sweep_goes_on(tmp_path: Path) -> None:
    out = cli(tmp_path, "-m", "train.lr=1e30,1e-3", *TINY)
    assert out.returncode != 0
    assert "diverged" in out.stderr.strip().splitlines()[-1]
    runs = {r.data.params["train.lr"]: r for r in runs_in(tmp_path)}
    assert runs["1e+30"].info.status == "FAILED"
    assert "loss is" in runs["1e+30"].data.tags["tdrg.status_reason"]
    assert runs["0.001"].info.status == "FINISHED"
    # the sweep's parent run ends as its children did (FAILED, with the counts), not RUNNING
    (parent,) = [r for r in runs_in(tmp_path, parents=True) if "tdrg.git_commit" not in r.data.tags]
    assert parent.info.status == "FAILED"
    assert parent.data.metrics["sweep/finished"] == parent.data.metrics["sweep/failed"] == 1


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["joblib", "basic"])
def test_stock_launchers_give_each_job_its_folder_log_and_run(tmp_path: Path, launcher) -> None:
    """One job = one folder with its .hydra snapshot and its own log = one FINISHED run."""
    out = cli(tmp_path, "-m", f"hydra/launcher={launcher}", "method=td,rg", "seed=range(2)", *TINY)
    assert out.returncode == 0, out.stderr[-3000:]
    runs = runs_in(tmp_path)
    assert len(runs) == 4 and {r.info.status for r in runs} == {"FINISHED"}
    assert len({r.data.tags["tdrg.sweep"] for r in runs}) == 1
    (sweep,) = (tmp_path / "multirun").iterdir()
    by_dir = {r.data.tags["tdrg.output_dir"]: r.info.run_name for r in runs}
    assert set(by_dir) == {str(sweep / str(n)) for n in range(4)}
    for job_dir, name in by_dir.items():
        assert (Path(job_dir) / ".hydra" / "config.yaml").exists()
        log = (Path(job_dir) / "train.log").read_text()
        assert f"{name}: final loss" in log  # this job's training lines, and no other job's
        others = set(by_dir.values()) - {name}
        assert not any(f"{o}: final loss" in log for o in others)
    progress = [line for line in out.stdout.splitlines() if "[tdrg.sweep]" in line]
    assert len(progress) == 4 and all("FINISHED" in line for line in progress)
    assert {line.split("] - [")[1].split("]")[0] for line in progress} == {
        f"{i}/4" for i in range(1, 5)
    }
    assert all("ETA" in line for line in progress)


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_training_into_a_real_mlflow_server_on_loopback(tmp_path: Path) -> None:
    """`tracking.uri=http://...`: the runs land in a real `mlflow server`, artifacts included."""
    import time

    import requests

    from tdrg.tracking.store_setup import prepare_sqlite

    port = free_port()
    prepare_sqlite(tmp_path / "server.db", f"sqlite:///{tmp_path}/server.db")  # no migrations
    server = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mlflow",
            "server",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--backend-store-uri",
            f"sqlite:///{tmp_path}/server.db",
            "--artifacts-destination",
            str(tmp_path / "server-artifacts"),
            "--workers",
            "1",
        ],
        cwd=tmp_path,
        env={**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"},  # no job runner
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    uri = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            try:
                if requests.get(f"{uri}/health", timeout=2).ok:
                    break
            except requests.RequestException:
                time.sleep(1)
        out = cli(tmp_path, "-m", f"tracking.uri={uri}", "method=td,rg", *TINY)
        assert out.returncode == 0, out.stderr[-3000:]
        client = MlflowClient(uri)
        exp = client.get_experiment_by_name("tdrg-gridworld")
        every = client.search_runs([exp.experiment_id])
        runs = [r for r in every if "tdrg.git_commit" in r.data.tags]  # not the sweep's parent
        assert sorted(r.info.status for r in runs) == ["FINISHED", "FINISHED"]
        (parent,) = [r for r in every if r not in runs]
        assert {r.data.tags["mlflow.parentRunId"] for r in runs} == {parent.info.run_id}
        assert "config.yaml" in {f.path for f in client.list_artifacts(runs[0].info.run_id)}
        assert any((tmp_path / "server-artifacts").rglob("MLmodel"))  # the logged model
    finally:
        server.terminate()
        server.wait(timeout=30)


@pytest.mark.slow
def test_online_sweep_over_two_envs(tmp_path: Path) -> None:
    out = cli(
        tmp_path,
        "-m",
        "setting=online",
        "env=gridworld,cartpole",
        "method=td,rg",
        "seed=range(2)",
        "setting.batch_size=8",
        "setting.warmup=20",
        "eval.every=10",
        "eval.draws=1",
        "eval.probe_episodes=3",
        *TINY,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    runs = runs_in(tmp_path)
    assert len(runs) == 8 and {r.info.status for r in runs} == {"FINISHED"}
    assert all(r.info.run_name.endswith("-online") for r in runs)
    for r in runs:
        want = {"eval/reward", "train/episode_return", "train/buffer_fill", "train/env_steps"}
        assert {*want, "eval/V_O"} <= set(r.data.metrics)
        assert r.data.metrics["train/env_steps"] == 20 + 20  # warm-up + one per gradient step
