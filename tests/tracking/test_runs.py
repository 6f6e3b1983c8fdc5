"""MLflow side against a real SQLite store: naming, batching, FAILED runs, bad stores."""

from __future__ import annotations

import time

import pytest
from mlflow.tracking import MlflowClient

from tdrg import tracking


def test_run_name_follows_the_contract() -> None:
    assert tracking.run_name("td", 3) == "td-s3"
    assert tracking.run_name("rg", 3, 0.87) == "rg-s3-g0.87"
    assert tracking.run_name("td", 0, setting="online") == "td-s0-online"
    assert tracking.run_name("residual", 0, phi=0.25) == "residual0.25-s0"


def test_metrics_are_logged_under_prefixed_names_and_read_back_by_legacy_name(
    sqlite_uri: str, tmp_path
) -> None:
    client = tracking.open_store(sqlite_uri)
    exp = tracking.experiment_id(client, "t", str(tmp_path / "artifacts"))
    with tracking.TrackedRun(client, exp, "r", {}) as tr:
        tr.metrics({"loss": 2e-9, "reward": 0.949999988079071, "V_s7": 1.5}, 10)
        tr.metric("robust_reward", 0.5, 3)  # the robustness curve is a table, not a metric
        tr.metric("final_loss", 1.09e-8, 20)
    got = MlflowClient(sqlite_uri).get_run(tr.run_id).data.metrics
    assert got == {
        "train/loss": 2e-9,
        "train/log10_loss": -8.699,
        "eval/reward": 0.95,
        "values/V_s07": 1.5,
        "final/loss": 1.09e-8,
        "final/log10_loss": -7.963,
    }
    pairs = [("train/loss", "loss"), ("values/V_s07", "V_s7"), ("final/loss", "final_loss")]
    for new, old in pairs:
        assert tracking.legacy_metric(new) == old and tracking.metric_name(old) == new
    assert tracking.legacy_metric("loss") == "loss"  # an old store's name reads as itself
    assert tracking.logged_value("threshold", -0.2 / (1 - 0.0) * 0.9999999999999991) == -0.2


def test_finished_run_has_params_and_all_batched_metrics(sqlite_uri: str, tmp_path) -> None:
    client = tracking.open_store(sqlite_uri)
    exp = tracking.experiment_id(client, "t", str(tmp_path / "artifacts"))
    assert tracking.experiment_id(client, "t", str(tmp_path / "artifacts")) == exp
    with tracking.TrackedRun(client, exp, "r1", {tracking.TAG_SWEEP: "s1"}) as tr:
        tr.log_params({f"p{i}": i for i in range(150)})  # more than one params batch
        for step in range(2500):  # more than two metric batches
            tr.metric("train/loss", 1.0 / (step + 1), step)
        tr.text("hello", "note.txt")
    run = MlflowClient(sqlite_uri).get_run(tr.run_id)
    assert run.info.status == "FINISHED" and run.info.run_name == "r1"
    assert len(run.data.params) == 150 and run.data.tags[tracking.TAG_SWEEP] == "s1"
    history = MlflowClient(sqlite_uri).get_metric_history(tr.run_id, "train/loss")
    assert len(history) == 2500 and history[-1].step == 2499
    log10 = MlflowClient(sqlite_uri).get_metric_history(tr.run_id, "train/log10_loss")
    assert [(m.step, m.value) for m in log10[:2]] == [(0, 0.0), (1, round(-0.30103, 4))]
    assert len(log10) == 2500  # beside every loss point (MLflow's log axis prints 1e-9 as "0")


def test_error_marks_the_run_failed_with_its_reason(sqlite_uri: str, tmp_path) -> None:
    client = tracking.open_store(sqlite_uri)
    exp = tracking.experiment_id(client, "t", str(tmp_path / "artifacts"))
    with pytest.raises(RuntimeError), tracking.TrackedRun(client, exp, "bad", {}) as tr:
        tr.metric("loss", 1.0, 0)
        raise RuntimeError("loss is nan at step 7")
    run = client.get_run(tr.run_id)
    assert run.info.status == "FAILED"
    assert run.data.tags[tracking.TAG_REASON] == "RuntimeError: loss is nan at step 7"
    assert run.data.metrics["train/loss"] == 1.0  # what was measured before the error is kept
    files = [f.path for f in client.list_artifacts(tr.run_id)]
    assert "error.txt" in files


def test_unreachable_server_fails_fast_with_one_line() -> None:
    t0 = time.perf_counter()
    with pytest.raises(tracking.TrackingError, match="unreachable") as info:
        tracking.open_store("http://127.0.0.1:9")
    assert time.perf_counter() - t0 < 10 and "\n" not in str(info.value)


def test_unusable_sqlite_store_is_reported(tmp_path) -> None:
    bad = tmp_path / "mlflow.db"
    bad.write_bytes(b"this is not a database" * 100)
    with pytest.raises(tracking.TrackingError, match="not usable"):
        tracking.open_store(f"sqlite:///{bad}")
    assert bad.read_bytes().startswith(b"this is not a database")  # left as it was


def _log_same_dataset(uri: str, i: int) -> str:
    from tdrg import tracking

    exp = tracking.open_experiment(
        type("T", (), {"uri": uri, "experiment": "race", "artifact_root": ""})()
    )
    with exp.start_run(f"r{i}", {}) as tr:
        tr.dataset("gridworld-grid", "abc123", 44, "tdrg:gridworld")
        return tr.run_id


@pytest.mark.slow
def test_parallel_jobs_logging_one_new_dataset_all_get_it(tmp_path) -> None:
    """Jobs of a sweep log the same dataset at once; each run ends with it as its input."""
    from concurrent.futures import ProcessPoolExecutor

    from mlflow.tracking import MlflowClient

    from tdrg import tracking

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    tracking.open_store(uri)
    with ProcessPoolExecutor(4) as pool:
        ids = list(pool.map(_log_same_dataset, [uri] * 8, range(8)))
    client = MlflowClient(uri)
    for run_id in ids:
        r = client.get_run(run_id)
        assert r.info.status == "FINISHED"
        assert [d.dataset.digest for d in r.inputs.dataset_inputs] == ["abc123"]


def test_the_experiment_note_says_the_trials_this_sweep_trains() -> None:
    from types import SimpleNamespace

    from tdrg.tracking.artifacts import experiment_note

    exp = SimpleNamespace(
        name="td_vs_rg_gridworld",
        note="quick: 8 of the paper's 80 trials, 20000 of its 30000 steps",
        trials={"quick": 2, "paper": 80},
    )
    assert experiment_note(exp, "quick") == (
        "td_vs_rg_gridworld: quick: 2 of the paper's 80 trials, 20000 of its 30000 steps"
    )
    other = SimpleNamespace(name="x", note="trials unspecified: 4 at quick", trials={"quick": 3})
    assert experiment_note(other, "quick").endswith("(this sweep: 3 trials)")


def test_a_store_fault_leaves_the_run_killed_and_resumable(sqlite_uri: str, tmp_path) -> None:
    """Issue 35: a run stopped by its store (here SQLite's "database or disk is full", wrapped
    as MLflow wraps it) is KILLED, as a resumable run is, with the cause in its reason; a full
    disk under the spool likewise. An error of the run itself stays FAILED."""
    import errno
    import sqlite3

    client = tracking.open_store(sqlite_uri)
    exp = tracking.experiment_id(client, "t", str(tmp_path / "artifacts"))
    full = sqlite3.OperationalError("database or disk is full")
    with pytest.raises(RuntimeError), tracking.TrackedRun(client, exp, "full", {}) as tr:
        tr.metric("loss", 1.0, 0)
        try:
            raise full
        except sqlite3.Error:
            raise RuntimeError("(raised as a result of Query-invoked autoflush; ...)")  # noqa: B904
    run = client.get_run(tr.run_id)
    assert run.info.status == "KILLED"
    reason = run.data.tags[tracking.TAG_REASON]
    assert reason.startswith("store fault: the disk is full") and "resumable" in reason
    spool_full = OSError(errno.ENOSPC, "No space left on device", "multirun/x/events.jsonl")
    with pytest.raises(OSError), tracking.TrackedRun(client, exp, "spool", {}) as tr2:
        raise spool_full
    assert client.get_run(tr2.run_id).info.status == "KILLED"
    with pytest.raises(OSError), tracking.TrackedRun(client, exp, "mine", {}) as tr3:
        raise OSError(errno.ENOENT, "No such file or directory", "data.npz")
    assert client.get_run(tr3.run_id).info.status == "FAILED"  # not the store's fault
