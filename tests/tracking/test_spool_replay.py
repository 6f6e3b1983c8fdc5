"""Replay of a spool into a local store: idempotent by (key, step), never moving a run back
from FINISHED, and `take_in` for a run that resumes (tdrg/tracking/replay.py)."""

from __future__ import annotations

import json
import time
from pathlib import Path

from mlflow.entities import Metric
from mlflow.tracking import MlflowClient

from tdrg import tracking
from tdrg.tracking import replay, spool


def _spooled_run(uri: str, tmp_path: Path, status: str | None) -> tuple[MlflowClient, str, Path]:
    """A run in the store with loss at steps 0..4, and a spool that holds steps 3..7 (3 and
    4 again, logged at other times as a resumed run would) and ends with `status`."""
    client = tracking.open_store(uri)
    exp = tracking.experiment_id(client, "e", str(tmp_path / "art"))
    run = client.create_run(exp, run_name="r", tags={"tdrg.status_reason": "old"})
    rid = run.info.run_id
    now = int(time.time() * 1000)
    client.log_batch(rid, metrics=[Metric("loss", float(s), now, s) for s in range(5)])
    sp = spool.Spool.create(
        tmp_path / "job",
        uri=uri,
        run_id=rid,
        placeholder=False,
        run_name="r",
        experiment_id=exp,
        experiment_name="e",
        tags={},
        start_time=now,
        reason="test",
    )
    sp.metrics([Metric("loss", float(s), now + 1000 + s, s) for s in range(3, 8)])
    sp.tags({"tdrg.status_reason": "Interrupted: stopped by SIGTERM"})
    if status:
        sp.terminated(status)
    return client, rid, sp.root


def _steps(client: MlflowClient, rid: str) -> list[int]:
    return sorted(m.step for m in client.get_metric_history(rid, "loss"))


def test_replay_sends_each_step_once_and_keeps_a_finished_run(tmp_path: Path, sqlite_uri) -> None:
    client, rid, root = _spooled_run(sqlite_uri, tmp_path, "KILLED")
    client.set_terminated(rid, "FINISHED")  # a rerun resumed the run and ended it
    client.delete_tag(rid, "tdrg.status_reason")
    out = replay.replay_one(root, client)
    assert (out.metrics, out.metrics_present) == (3, 2)
    assert _steps(client, rid) == list(range(8))
    run = client.get_run(rid)
    assert run.info.status == "FINISHED" and out.kept
    assert "tdrg.status_reason" not in run.data.tags  # the spool's reason is stale
    again = replay.replay_one(root, client, force=True)
    assert again.metrics == 0 and _steps(client, rid) == list(range(8))


def test_replay_of_a_running_run_sets_the_spooled_status(tmp_path: Path, sqlite_uri) -> None:
    client, rid, root = _spooled_run(sqlite_uri, tmp_path, "KILLED")
    out = replay.replay_one(root, client)
    run = client.get_run(rid)
    assert run.info.status == "KILLED" and out.status == "KILLED" and not out.kept
    assert run.data.tags["tdrg.status_reason"] == "Interrupted: stopped by SIGTERM"


def test_a_killed_run_without_spooled_status_stays_killed(tmp_path: Path, sqlite_uri) -> None:
    client, rid, root = _spooled_run(sqlite_uri, tmp_path, None)
    client.set_terminated(rid, "KILLED")  # marked by the next command's store check
    assert replay.replay_one(root, client).status == "KILLED"
    assert client.get_run(rid).info.status == "KILLED"  # resumable, not FAILED


def test_take_in_sends_the_data_not_the_status_and_marks_the_folder(
    tmp_path: Path, sqlite_uri
) -> None:
    client, rid, root = _spooled_run(sqlite_uri, tmp_path, "KILLED")
    client.set_terminated(rid, "KILLED")
    out = replay.take_in(root, client, rid)
    assert out is not None and out.metrics == 3
    assert _steps(client, rid) == list(range(8))
    assert client.get_run(rid).info.status == "KILLED"
    assert json.loads((root / replay.REPLAYED).read_text())["run_id"] == rid
    assert replay.take_in(root, client, rid) is None  # done once
    assert replay.replay_one(root, client).skipped  # a later replay finds it sent


def test_a_torn_last_line_is_dropped_said_and_the_rest_replays(tmp_path: Path, sqlite_uri) -> None:
    """A write cut short (a full disk, a kill mid-line) leaves a torn last record: the replay
    sends every complete record before it and says how many lines it dropped, no traceback."""
    client, rid, root = _spooled_run(sqlite_uri, tmp_path, None)
    client.set_terminated(rid, "KILLED")
    events = root / spool.EVENTS
    whole = events.read_text()
    torn = json.dumps({"event": "metrics", "metrics": [["loss", 8.0, 0, 8]]})[:25]
    events.write_text(whole + torn)  # no newline: the write stopped mid-record
    sp = spool.read(root)
    assert sp.dropped == 1 and sorted(s for _, _, _, s in sp.metrics) == [3, 4, 5, 6, 7]
    out = replay.replay_one(root, client)
    assert _steps(client, rid) == list(range(8))  # steps 5-7 from the spool, 8 was torn
    said = "1 torn line(s) after the last complete record dropped"
    assert out.dropped == 1 and said in out.line()


def test_everything_after_a_corrupt_record_is_left_out_so_the_replay_is_a_prefix() -> None:
    good = [json.dumps({"event": "run", "run_id": "x"}), json.dumps({"event": "tags", "tags": {}})]
    lines, dropped = spool.complete_records("\n".join([*good, '{"event": "metr', good[1], ""]))
    assert [e["event"] for e in lines] == ["run", "tags"] and dropped == 2
    assert spool.complete_records("\n".join(good)) == ([json.loads(g) for g in good], 0)
    assert spool.complete_records('[1, 2]\n{"event": "run"}') == ([], 2)  # no event: not a record
