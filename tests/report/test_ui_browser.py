"""The issue's "done when", in headless Chromium on a store the demo made (at toy sizes): the
printed link opens the runs table on the comparison's columns, the report renders inside
MLflow's artifact viewer, and every training run holds an MLflow model."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import requests
from mlflow.tracking import MlflowClient

from tdrg.report import ui
from tdrg.report.__main__ import main as report

from . import browser, tiny_store
from .cdp import Page

pytestmark = pytest.mark.slow

WANTED = ["method.name", "seed", "tdrg.regime", "final/reward", "final/log10_loss"]
HEADERS = (
    "JSON.stringify(Array.from(document.querySelectorAll('[role=columnheader][col-id]'))"
    ".map(h => [h.innerText.trim(), h.getBoundingClientRect().left, "
    "h.getBoundingClientRect().right]))"
)
GRID_RIGHT = "document.querySelector('.ag-body-viewport, .ag-root').getBoundingClientRect().right"
IMAGES = "JSON.stringify(Array.from(document.images).map(i => i.complete ? i.naturalWidth : -1))"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """The demo's sweep (TD vs RG, Grid World, 2 trials) at toy sizes, its report, and the
    MLflow UI as `make ui` serves it."""
    browser.chromium()
    root = tmp_path_factory.mktemp("demo")
    uri = tiny_store.build(root, {"td_vs_rg_gridworld": ["experiment.trials.quick=2"]})
    assert report(["--uri", uri, "--out", str(root / "report")]) == 0
    port = free_port()
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri]
        + ["--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
        cwd=root,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        end = time.monotonic() + 90
        while True:
            try:
                if requests.get(f"{base}/health", timeout=2).ok:
                    break
            except requests.RequestException:
                pass
            assert time.monotonic() < end, "mlflow ui did not start"
            time.sleep(0.5)
        yield uri, base
    finally:
        os.killpg(proc.pid, 15)
        proc.wait(timeout=30)


def test_the_printed_link_shows_the_comparison_without_a_click(served):
    uri, base = served
    (link,) = [url for name, url in ui.links(uri, base) if name == "tdrg-gridworld"]
    assert "workflowType=machine_learning&viewStateShareKey=" in link
    with Page(1920, 1080) as p:
        p.goto(link)
        p.wait("document.querySelectorAll('[role=row]').length >= 5", 90)  # 4 runs, the sweep
        time.sleep(2)
        headers = {t: (left, right) for t, left, right in json.loads(p.eval(HEADERS))}
        right_edge = p.eval(GRID_RIGHT)
        for name in WANTED:
            assert name in headers, (name, sorted(headers))
            left, right = headers[name]
            assert left >= 0 and right <= right_edge + 1, (name, left, right, right_edge)
        text = p.eval("document.body.innerText")
        assert "td-s0" in text and "rg-s1" in text
        p.screenshot(browser.ARTIFACTS / "runs-table.png")


def test_the_report_renders_inside_mlflow(served, tmp_path):
    uri, base = served
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("tdrg-report")
    (run,) = client.search_runs([exp.experiment_id])
    url = f"{base}/#/experiments/{exp.experiment_id}/runs/{run.info.run_id}/artifacts/index.html"
    with Page(1600, 1000) as p:
        p.goto(url)
        p.wait("document.querySelector('iframe') !== null", 90)
        frames = p.wait(
            "(() => { const f = document.querySelector('iframe'); return f && f.src; })()", 30
        )
        assert frames
        child = [f for f in p.frames()[1:] if f.get("url", "").startswith("blob:")]
        assert child, p.frames()
        ctx = p.frame_context(child[0]["id"])
        p.wait("document.images.length > 5", 30, ctx)
        widths = p.wait(
            f"(() => {{ const w = {IMAGES}; return JSON.parse(w).every(x => x > 0) && w; }})()",
            30,
            ctx,
        )
        assert min(json.loads(widths)) > 0
        p.screenshot(browser.ARTIFACTS / "report-in-mlflow.png")
    runs_read = client.download_artifacts(
        run.info.run_id, "runs_read.json", str(Path(uri[10:]).parent)
    )
    assert Path(runs_read).stat().st_size > 100


def test_every_training_run_holds_a_model(served):
    import mlflow

    uri, _ = served
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("tdrg-gridworld")
    runs = [r for r in client.search_runs([exp.experiment_id]) if "tdrg.git_commit" in r.data.tags]
    assert len(runs) == 4
    mlflow.set_tracking_uri(uri)
    for r in runs:
        assert "model/MLmodel" in {f.path for f in client.list_artifacts(r.info.run_id, "model")}
        assert r.data.tags["mlflow.log-model.history"]
        mlflow.pytorch.load_model(f"runs:/{r.info.run_id}/model")
