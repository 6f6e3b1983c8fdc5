"""The bulk metric read equals MlflowClient.get_metric_history (NaN and inf included); a store
that cannot be read is one line."""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from tdrg.report import query


def _same(bulk, client, rid, key):
    pts = client.get_metric_history(rid, key)
    latest = {}
    for p in sorted(pts, key=lambda p: (p.step, p.timestamp)):
        latest[p.step] = p.value
    steps, values = bulk[rid][key]
    assert list(steps) == sorted(latest)
    want = [latest[s] for s in sorted(latest)]
    for got, exp in zip(values, want, strict=True):
        assert (math.isnan(got) and math.isnan(exp)) or got == exp


def test_bulk_read_equals_get_metric_history(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(uri)
    exp = client.create_experiment("t")
    rid = client.create_run(exp).info.run_id
    vals = [1.0, float("nan"), float("inf"), -float("inf"), 0.5]
    for i, v in enumerate(vals):
        client.log_metric(rid, "x", v, step=i, timestamp=1000 + i)
    client.log_metric(rid, "x", 7.0, step=4, timestamp=5000)  # a later point at step 4 wins
    for i in range(3):
        client.log_metric(rid, "y", i * 2.0, step=10 * i, timestamp=1)
    other = client.create_run(exp).info.run_id
    client.log_metric(other, "x", 3.0, step=0)
    bulk = query.bulk_histories_sqlite(query.sqlite_path(uri), [rid])
    assert set(bulk) == {rid}
    _same(bulk, client, rid, "x")
    _same(bulk, client, rid, "y")
    steps, v = bulk[rid]["x"]
    assert math.isnan(v[1]) and v[4] == 7.0
    assert v[2] == np.finfo(float).max  # MLflow stores +inf as float max; so does the bulk read


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    "uri, line",
    [
        (
            "garbage://x",
            "tdrg.report: tracking.uri 'garbage://x': scheme 'garbage' is not supported",
        ),
        (
            "http://127.0.0.1:{port}",
            "tdrg.report: tracking server http://127.0.0.1:{port} is unreachable",
        ),
    ],
)
def test_an_unusable_store_is_one_line_in_seconds(tmp_path, uri, line):
    port = _free_port()
    uri, line = uri.format(port=port), line.format(port=port)
    t0 = time.monotonic()
    out = subprocess.run(
        [sys.executable, "-m", "tdrg.report", "--uri", uri, "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 1 and time.monotonic() - t0 < 60
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(line), out.stderr[-2000:]
    assert not (tmp_path / "r").exists()
