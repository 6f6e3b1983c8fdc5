"""A tracking server that goes away: bounded retries, the spool, its replay (tdrg/tracking/).

The slow tests start a real `mlflow server` on a free loopback port with a tmp SQLite store,
kill it (SIGKILL) under a real training job, restart it on the same store and replay.
"""

from __future__ import annotations

import http.server
import math
import os
import re
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest
import requests
from mlflow.entities import LoggedModelStatus, Metric
from mlflow.exceptions import MlflowException, RestException
from mlflow.tracking import MlflowClient

from tdrg import tracking
from tdrg.tracking import replay, spool
from tdrg.tracking.serve import MlflowServer, free_port
from tdrg.tracking.store_setup import prepare_sqlite
from tests import forkrun
from tests.test_train_cli import cli

KNOBS = [
    "MLFLOW_HTTP_REQUEST_MAX_RETRIES",
    "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR",
    "MLFLOW_HTTP_REQUEST_BACKOFF_JITTER",
    "MLFLOW_HTTP_REQUEST_TIMEOUT",
]
TIMING = {"train_seconds", "eval_seconds", "tracking_seconds"}
"""Wall-time metrics (`time/…` now), with the machine's `system/…` ones the only metrics two
runs of one config do not share bit for bit."""
JOB = [
    "env=gridworld",
    "train.steps=6000",
    "train.hidden=[8,8]",
    "train.log_every=1",  # 2 points a step: a metric batch (1000 points) every 500 steps
    "eval.every=200",
    "train.progress=false",
]
REPLAY = "python -m tdrg.tracking replay"
LINE = re.compile(
    r"tdrg: error: tracking server (\S+) unreachable; run data spooled to (\S+); "
    r"replay with: python -m tdrg\.tracking replay (\S+)"
)


@pytest.fixture(autouse=True)
def _restore_state(monkeypatch: pytest.MonkeyPatch):
    """bound_retries writes MLflow's knobs into os.environ; spool keeps down-servers per
    process: give both back after each test."""
    for k in KNOBS:
        monkeypatch.setenv(k, os.environ.get(k, ""))
        if not os.environ[k]:
            monkeypatch.delenv(k)
    yield
    spool._down.clear()


class Server(MlflowServer):
    """A real `mlflow server` (one worker) on 127.0.0.1:port over a SQLite store in root."""

    def __init__(self, root: Path, port: int | None = None) -> None:
        super().__init__(f"sqlite:///{root / 'server.db'}", root, port)

    def start(self, timeout: float = 180.0) -> Server:
        db = self.root / "server.db"
        prepare_sqlite(db, f"sqlite:///{db}")  # a copy of the cached empty store: no migrations
        super().start(timeout)
        return self


@pytest.fixture
def server(tmp_path: Path):
    srv = Server(tmp_path / "server")
    yield srv
    srv.kill()


def closed_port_uri() -> str:
    return f"http://127.0.0.1:{free_port()}"  # nothing listens: connection refused


# --- fast: the retry bound, what counts as a dead server, the spool's format -------------


@pytest.mark.parametrize("seconds", [1, 2, 5, 10, 30, 60, 300, 3600])
def test_retry_plan_fits_the_budget(seconds: float) -> None:
    plan = spool.retry_plan(seconds)
    assert plan.worst <= seconds
    assert plan.sleeps <= seconds / 3 and 0 <= plan.retries <= 10 and plan.timeout >= 1


@pytest.mark.parametrize("value", ["0", "-5"])
def test_retry_seconds_must_be_positive(value: str) -> None:
    from hydra import compose, initialize_config_dir

    from tdrg.config import ConfigError, register, to_config
    from tdrg.train import CONF_DIR

    register()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        d = compose(config_name="config", overrides=[f"tracking.retry_seconds={value}"])
    with pytest.raises(ConfigError, match=r"tracking.retry_seconds must be in \(0, 3600"):
        to_config(d)


def test_knobs_reach_mlflow_and_a_dead_server_is_given_up_on_in_time() -> None:
    from mlflow.environment_variables import (
        MLFLOW_HTTP_REQUEST_MAX_RETRIES,
        MLFLOW_HTTP_REQUEST_TIMEOUT,
    )

    plan = spool.bound_retries(6)  # 3 tries, a sleep of 2 s before the third
    assert (plan.retries, plan.sleeps, plan.timeout) == (2, 2, 1)
    assert MLFLOW_HTTP_REQUEST_MAX_RETRIES.get() == plan.retries
    assert MLFLOW_HTTP_REQUEST_TIMEOUT.get() == plan.timeout
    client = MlflowClient(closed_port_uri())
    t0 = time.monotonic()
    with pytest.raises(MlflowException) as err:
        client.create_run("0")
    took = time.monotonic() - t0
    assert 1.5 < took < 8, took  # MLflow's defaults sleep 4+8+...+128 s before giving up
    assert spool.server_down(err.value)


def test_a_server_that_never_answers_is_given_up_on_in_time() -> None:
    """A listening socket nobody reads: connections open, no answer ever comes (a hung or
    stopped server). The tries' timeouts bound the wait."""
    plan = spool.bound_retries(6)  # 3 tries of 1 s each + 2 s of sleep: 5 s at worst
    with socket.socket() as hung:
        hung.bind(("127.0.0.1", 0))
        hung.listen(16)
        client = MlflowClient(f"http://127.0.0.1:{hung.getsockname()[1]}")
        t0 = time.monotonic()
        with pytest.raises(MlflowException) as err:  # log_batch: MLflow retries it on timeouts
            client.log_batch("abc", metrics=[Metric("loss", 1.0, 0, 0)])
        took = time.monotonic() - t0
    assert plan.worst - 2 < took < plan.worst + 3, took  # MLflow's default: 8 tries of 120 s
    assert spool.server_down(err.value)


def test_an_answer_that_is_a_bad_request_is_not_a_dead_server() -> None:
    assert not spool.server_down(MlflowException("bad", error_code="INVALID_PARAMETER_VALUE"))
    assert not spool.server_down(
        RestException({"error_code": "RESOURCE_DOES_NOT_EXIST", "message": "no run"})
    )
    assert not spool.server_down(ValueError("a bug of ours"))
    assert spool.server_down(RestException({"error_code": "INTERNAL_ERROR", "message": "db"}))


def test_spool_round_trip(tmp_path: Path) -> None:
    sp = spool.Spool.create(
        tmp_path / "job",
        uri="http://127.0.0.1:1",
        run_id="abc",
        run_name="gridworld-td-g0.95-offline-s0",
        experiment_id="7",
        experiment_name="tdrg-gridworld",
        tags={"tdrg.env": "gridworld"},
        start_time=123,
        placeholder=False,
        reason="MlflowException: API request ... failed with exception ...",
    )
    assert sp.root == (tmp_path / "job" / "unsent" / "abc").resolve()
    sp.params({"seed": "0", "gamma": "0.95"})
    sp.tags({"tdrg.regime": "good"})
    points = [
        Metric("loss", 0.5, 1000, 0),
        Metric("V_T", math.nan, 1001, 1),
        Metric("V_O", math.inf, 1002, 2),
    ]
    sp.metrics(points)
    sp.metrics([Metric("loss", 0.25, 1003, 1)])
    f = tmp_path / "state_dict.pt"
    f.write_bytes(b"\x00weights")
    sp.artifact(f, "model")
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "a.csv").write_text("x\n1\n")
    sp.artifact(tmp_path / "tables", None)  # a folder, as log_artifact takes one
    sp.text("seed: 0\n", "config.yaml")
    sp.dataset("gridworld-offline", "d1g", "src", '{"num_rows": 44}', "training")
    sp.terminated("FINISHED")

    back = spool.read(sp.root)
    assert back.run["run_id"] == "abc" and back.run["experiment_name"] == "tdrg-gridworld"
    assert back.run["tags"] == {"tdrg.env": "gridworld"} and back.run["start_time"] == 123
    assert back.params == {"seed": "0", "gamma": "0.95"}
    assert back.tags == {"tdrg.regime": "good"}
    assert [m[0] for m in back.metrics] == ["loss", "V_T", "V_O", "loss"]
    assert math.isnan(back.metrics[1][1]) and back.metrics[2][1] == math.inf
    assert back.metrics[3] == ("loss", 0.25, 1003, 1)
    assert back.artifacts == {
        "model/state_dict.pt": "model",
        "tables": None,
        "config.yaml": None,
    }
    assert (sp.root / "artifacts" / "model" / "state_dict.pt").read_bytes() == b"\x00weights"
    assert (sp.root / "artifacts" / "tables" / "a.csv").read_text() == "x\n1\n"
    assert back.datasets[0]["digest"] == "d1g" and back.status == "FINISHED"
    assert spool.find(tmp_path) == [sp.root] and spool.find(sp.root) == [sp.root]


def test_run_without_a_server_is_spooled_under_a_placeholder(tmp_path: Path) -> None:
    """The server went away before the runs were created: each one is spooled, the second
    without waiting on the server again, and the job ends with the one line."""
    spool.bound_retries(3)
    uri = closed_port_uri()
    exp = tracking.Experiment(MlflowClient(uri), "0", "tdrg-gridworld")
    with pytest.raises(spool.Unsent) as err, spool.raise_if_unsent():
        t0 = time.monotonic()
        with exp.start_run("r0", {tracking.TAG_OUTPUT_DIR: str(tmp_path)}) as tr:
            tr.log_params({"seed": 0})
            tr.metric("loss", 1.0, 0)
        t1 = time.monotonic()
        with exp.start_run("r1", {tracking.TAG_OUTPUT_DIR: str(tmp_path)}) as tr1:
            tr1.metric("loss", 2.0, 0)
        assert t1 - t0 < 10
        assert time.monotonic() - t1 < 0.5  # the second run does not try the server again
    assert tr.run_id.startswith(spool.PLACEHOLDER) and tr.run is None
    where = tmp_path.resolve() / "unsent"
    assert str(err.value) == (
        f"tracking server {uri} unreachable; run data spooled to {where}; "
        f"replay with: python -m tdrg.tracking replay {where}"
    )
    import pickle  # a sweep's joblib launcher sends a job's error back to the parent process

    assert str(pickle.loads(pickle.dumps(err.value))) == str(err.value)
    in_sweep = err.value.in_sweep(tmp_path)
    assert str(in_sweep).endswith(f"spooled to {tmp_path}; replay with: {REPLAY} {tmp_path}")
    assert str(pickle.loads(pickle.dumps(in_sweep))) == str(in_sweep)
    back = spool.read(where / tr.run_id)
    assert back.run["placeholder"] and back.run["run_name"] == "r0"
    assert back.params == {"seed": "0"} and back.metrics[0][:2] == ("train/loss", 1.0)
    assert back.status == "FINISHED" and spool.read(where / tr1.run_id).metrics[0][1] == 2.0


# --- slow: a real server, killed under a real job ----------------------------------------


def _v(value: float) -> float | str:
    """A metric value that compares equal to itself (NaN does not)."""
    return "nan" if math.isnan(value) else value


def _points(client: MlflowClient, run_id: str) -> dict[str, list[tuple[int, float | str]]]:
    """Per metric key (the wall-time ones aside), every (step, value) point, sorted."""
    run = client.get_run(run_id)
    out = {}
    for key in run.data.metrics:
        if key not in TIMING and not key.startswith(("time/", "system/")):
            hist = client.get_metric_history(run_id, key)
            out[key] = sorted((m.step, _v(m.value)) for m in hist)
    return out


def _replay(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return forkrun.run("tdrg.tracking", ["replay", *args], cwd, timeout=300)


@pytest.mark.slow
def test_server_killed_mid_run_spools_and_replay_restores_every_point(
    tmp_path: Path, server: Server
) -> None:
    server.start()
    job = tmp_path / "job"
    job.mkdir()
    args = [*JOB, f"tracking.uri={server.uri}", "tracking.retry_seconds=5"]
    proc = forkrun.popen("tdrg.train", args, job)
    client = MlflowClient(server.uri)
    run_id, deadline = None, time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:  # the run has its first batch
        exps = client.search_experiments()
        runs = client.search_runs([e.experiment_id for e in exps]) if exps else []
        if runs and client.get_metric_history(runs[0].info.run_id, "train/loss"):
            run_id = runs[0].info.run_id
            break
        time.sleep(0.2)
    assert run_id is not None, proc.communicate()[1][-3000:]
    server.kill()
    killed = time.monotonic()
    out, err = proc.communicate(timeout=300)
    after_kill = time.monotonic() - killed
    print(f"job ended {after_kill:.1f} s after the kill, exit code {proc.returncode}")
    assert after_kill < 60
    assert proc.returncode == 3, err[-3000:]
    last = err.strip().splitlines()[-1]
    m = LINE.fullmatch(last)
    assert m and m[1] == server.uri and m[2] == m[3], last
    where = Path(m[2])
    assert where.name == run_id and where.parent.name == "unsent"
    (log,) = job.glob("multirun/single/*/train.log")
    assert last.removeprefix("tdrg: error: ") in log.read_text()  # logged too
    sp = spool.read(where)
    assert not sp.run["placeholder"] and sp.status == "FINISHED" and sp.metrics
    assert sp.run["experiment_name"] == "tdrg-gridworld"

    server.start()  # the same store and port: the run is there, RUNNING, with part of its data
    before = client.get_run(run_id)
    assert before.info.status == "RUNNING"
    n_before = sum(len(v) for v in _points(client, run_id).values())

    first = _replay(tmp_path, str(where))
    assert first.returncode == 0, first.stderr[-3000:]
    (line,) = first.stdout.strip().splitlines()
    print(line)
    assert line.startswith(f"td-s0 ({run_id}, existing run)")
    sent = int(re.search(r"(\d+) metric points sent", line)[1])
    assert sent > 0

    after = client.get_run(run_id)
    assert after.info.status == "FINISHED"
    assert after.data.tags[tracking.TAG_SPOOLED].endswith(f"replayed from {where}")
    replayed = _points(client, run_id)
    spooled = {(k, s, _v(v)) for k, v, _, s in sp.metrics}
    on_server = {(k, s, v) for k, pts in replayed.items() for s, v in pts}
    assert {
        p for p in spooled if p[0] not in TIMING and not p[0].startswith(("time/", "system/"))
    } <= on_server
    assert sum(len(v) for v in replayed.values()) > n_before

    # A reference: the same config against the healthy server logs exactly these points.
    ref_job = tmp_path / "ref"
    ref_job.mkdir()
    ref = cli(ref_job, *args, "tracking.experiment=reference")
    assert ref.returncode == 0, ref.stderr[-3000:]
    (ref_run,) = client.search_runs([client.get_experiment_by_name("reference").experiment_id])
    reference = _points(client, ref_run.info.run_id)
    assert replayed == reference  # every point, none twice
    assert sum(len(v) for v in reference.values()) > 12000
    want = {k: v for k, v in ref_run.data.params.items() if k != "tracking.experiment"}
    assert {k: v for k, v in after.data.params.items() if k != "tracking.experiment"} == want
    for tag in ("tdrg.regime", tracking.TAG_FINAL_FINGERPRINT):
        assert after.data.tags[tag] == ref_run.data.tags[tag]

    def files(rid: str, path: str | None = None) -> set[str]:
        out = set()
        for f in client.list_artifacts(rid, path):
            out |= files(rid, f.path) if f.is_dir else {f.path}
        return out

    assert files(run_id) == files(ref_run.info.run_id) >= {"config.yaml", "tables/robustness.csv"}
    assert "logged model m-" in line  # the spooled model, logged by the replay
    (model,) = client.search_logged_models(
        [after.info.experiment_id], filter_string=f"source_run_id = '{run_id}'"
    )
    (ref_model,) = client.search_logged_models(
        [ref_run.info.experiment_id], filter_string=f"source_run_id = '{ref_run.info.run_id}'"
    )
    assert model.status == ref_model.status == LoggedModelStatus.READY
    assert {m.key: m.value for m in model.metrics} == {m.key: m.value for m in ref_model.metrics}
    assert "final/loss" in {m.key for m in model.metrics}
    assert [o.model_id for o in after.outputs.model_outputs] == [model.model_id]
    assert [d.dataset.digest for d in after.inputs.dataset_inputs] == [
        d.dataset.digest for d in ref_run.inputs.dataset_inputs
    ]

    again = _replay(tmp_path, str(where))  # the marker: nothing sent
    assert again.returncode == 0 and "already replayed" in again.stdout
    forced = _replay(tmp_path, str(job), "--force")  # every spool under the job: still none twice
    assert forced.returncode == 0, forced.stderr[-3000:]
    assert "0 metric points sent" in forced.stdout and "0 params sent" in forced.stdout
    assert _points(client, run_id) == reference
    assert [m.model_id for m in client.search_logged_models([after.info.experiment_id])] == [
        model.model_id
    ]  # replayed again: still the one model


@pytest.mark.slow
def test_a_run_the_server_never_got_is_created_by_the_replay(
    tmp_path: Path, server: Server
) -> None:
    spool.bound_retries(2)
    dead = closed_port_uri()
    tags = {tracking.TAG_OUTPUT_DIR: str(tmp_path), "tdrg.env": "gridworld"}
    with (
        pytest.raises(spool.Unsent) as err,
        spool.raise_if_unsent(),
        tracking.Experiment(MlflowClient(dead), "0", "tdrg-spooled").start_run("r0", tags) as tr,
    ):
        tr.log_params({"seed": 0, "gamma": 0.95})
        tr.metrics({"loss": 0.5, "V_T": math.nan}, 1)
        tr.metric("loss", 0.25, 2)
        tr.text("seed: 0\n", "config.yaml")
        tr.dataset("gridworld-offline", "d1g", 44, "tdrg.envs:gridworld.dataset")
        raise RuntimeError("diverged at step 2")  # the run's own failure travels too
    where = err.value.where
    server.start()
    first = _replay(tmp_path, str(where), "--uri", server.uri)
    assert first.returncode == 0, first.stderr[-3000:]
    # 2 losses (each with its train/log10_loss point) and one NaN V_T
    assert "created" in first.stdout and "5 metric points sent" in first.stdout
    client = MlflowClient(server.uri)
    (run,) = client.search_runs([client.get_experiment_by_name("tdrg-spooled").experiment_id])
    assert run.info.run_name == "r0" and run.data.tags["tdrg.env"] == "gridworld"
    assert run.info.status == "FAILED"
    assert run.data.tags[tracking.TAG_REASON] == "RuntimeError: diverged at step 2"
    assert run.data.params == {"seed": "0", "gamma": "0.95"}
    loss = client.get_metric_history(run.info.run_id, "train/loss")
    assert sorted((m.step, m.value) for m in loss) == [(1, 0.5), (2, 0.25)]
    assert math.isnan(client.get_metric_history(run.info.run_id, "eval/V_T")[0].value)
    assert {f.path for f in client.list_artifacts(run.info.run_id)} == {
        "config.yaml",
        "error.txt",
    }
    assert run.inputs.dataset_inputs[0].dataset.digest == "d1g"
    (where / replay.REPLAYED).unlink()  # without the marker: the same run, nothing twice
    again = _replay(tmp_path, str(where), "--uri", server.uri)
    assert again.returncode == 0 and "existing run" in again.stdout, again.stderr[-2000:]
    assert "0 metric points sent" in again.stdout
    assert len(client.search_runs([run.info.experiment_id])) == 1
    assert len(client.get_metric_history(run.info.run_id, "train/loss")) == 2


class DiesOnFirstRunLookup(http.server.BaseHTTPRequestHandler):
    """A proxy in front of a real server that passes every call on until the job, past its
    store check (the second `/health`: the command's, then the job's), first looks for runs
    (`runs/search`), then hangs up on every call: a server that dies before the run exists."""

    target = ""
    dead = threading.Event()
    checks: list[str] = []

    def _forward(self) -> None:
        if self.path.startswith("/health"):
            self.checks.append(self.path)
        if self.dead.is_set() or ("/runs/search" in self.path and len(self.checks) >= 2):
            self.dead.set()
            self.close_connection = True  # no answer at all
            return
        size = int(self.headers.get("Content-Length") or 0)
        body = self.rfile.read(size) if size else None
        keep = {
            k: v for k, v in self.headers.items() if k.lower() not in ("host", "content-length")
        }
        r = requests.request(self.command, self.target + self.path, data=body, headers=keep)
        self.send_response(r.status_code)
        for k, v in r.headers.items():
            if k.lower() not in ("transfer-encoding", "content-encoding", "content-length"):
                self.send_header(k, v)
        self.send_header("Content-Length", str(len(r.content)))
        self.end_headers()
        self.wfile.write(r.content)

    do_GET = do_POST = _forward  # noqa: N815 (http.server's names)

    def log_message(self, *args: object) -> None:
        pass


@pytest.mark.slow
def test_a_server_gone_before_the_run_exists_is_one_line(tmp_path: Path, server) -> None:
    """Issue 35 (found by benchmarks/server_load.py): no run to spool for, so one line, exit
    2, no traceback, nothing claimed as spooled; the same command, once the server answers,
    trains the run."""
    server.start()
    handler = type(
        "Proxy", (DiesOnFirstRunLookup,), {"target": server.uri, "dead": threading.Event()}
    )
    proxy = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=proxy.serve_forever, daemon=True).start()
    uri = f"http://127.0.0.1:{proxy.server_address[1]}"
    try:
        out = cli(tmp_path, *JOB, f"tracking.uri={uri}", "tracking.retry_seconds=2")
    finally:
        proxy.shutdown()
    assert out.returncode == 2, out.stderr[-2000:]
    assert out.stderr.strip().splitlines()[-1] == (
        f"tdrg: error: tracking server {uri} unreachable (no MLflow run was created); run the "
        "same command once it answers"
    )
    assert "Traceback" not in out.stderr and not list(tmp_path.glob("multirun/single/*/unsent"))
    client = MlflowClient(server.uri)
    exps = [e.experiment_id for e in client.search_experiments()]
    assert client.search_runs(exps) == []
    again = cli(tmp_path, *JOB, f"tracking.uri={server.uri}")
    assert again.returncode == 0, again.stderr[-2000:]
    assert [r.info.status for r in client.search_runs(exps)] == ["FINISHED"]
