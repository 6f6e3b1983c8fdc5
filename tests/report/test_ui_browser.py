"""The issue's "done when", in headless Chromium on a store the demo made (at toy sizes): the
printed link opens the runs table on the comparison's columns, the report renders inside
MLflow's artifact viewer, and every training run holds an MLflow model."""

from __future__ import annotations

import json
import os
import re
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
from tdrg.tracking import view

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
DATA_ROWS = ".ag-center-cols-container [role=row]"
ROW_TEXTS = (
    f"JSON.stringify(Array.from(document.querySelectorAll('{DATA_ROWS}')).map(r => r.innerText))"
)
CLOSE_ASSISTANT = (
    "(() => { const b = Array.from(document.querySelectorAll('[data-assistant-ui] button'))"
    ".find(b => (b.getAttribute('aria-label') || '').toLowerCase().includes('close'));"
    " if (b) b.click(); return !!b; })()"
)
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
    """At 1366 x 768, once MLflow's Assistant panel is closed (it opens by itself on a
    browser's first visit to a local server, and MLflow remembers it closed), every comparison
    column is on screen with its whole header; the runs are grouped by method, groups open;
    the sweep's parent run is filtered out."""
    uri, base = served
    (link,) = [url for name, url in ui.links(uri, base) if name == "tdrg-gridworld"]
    assert "workflowType=machine_learning&viewStateShareKey=" in link
    with Page(1366, 768) as p:
        p.goto(link)
        p.wait(f"document.querySelectorAll('{DATA_ROWS}').length >= 4", 90)
        time.sleep(2)
        p.eval(CLOSE_ASSISTANT)
        p.wait(f"{GRID_RIGHT} > 1300", 20)
        headers = {t: (left, right) for t, left, right in json.loads(p.eval(HEADERS))}
        right_edge = p.eval(GRID_RIGHT)
        for name in WANTED:
            assert name in headers, (name, sorted(headers))
            left, right = headers[name]
            assert left >= 0 and right <= right_edge + 1, (name, left, right, right_edge)
            assert right - left >= view.header_width(_column(name)) - 1, name
        text = p.eval("document.body.innerText")
        assert "td-s0" in text and "rg-s1" in text
        rows = json.loads(p.eval(ROW_TEXTS))
        groups = [r for r in rows if "(average)" in r]  # a group's row holds its averages
        assert len(groups) == 2 and len(rows) == 6, rows  # td, rg and their runs; no parent
        assert "sweep-" not in text
        p.screenshot(browser.ARTIFACTS / "runs-table.png")


def _column(header: str) -> str:
    (col,) = [c for c in view.columns("gridworld") if c.split(".", 1)[1].strip("`") == header]
    return col


def test_the_loss_chart_reads_in_decades(served):
    """The view's first chart is `train/log10_loss` on a linear axis: its tick labels are the
    decades themselves, where MLflow's log axis of `train/loss` prints small losses as "0"."""
    uri, base = served
    (link,) = [url for name, url in ui.links(uri, base) if name == "tdrg-gridworld"]
    with Page(1600, 1000) as p:
        p.goto(link + "&compareRunsMode=CHART")
        ticks = json.loads(
            p.wait(
                "(() => { const t = Array.from(document.querySelectorAll('.js-plotly-plot'))"
                ".map(pl => Array.from(pl.querySelectorAll('.ytick text'))"
                ".map(x => x.textContent));"
                " return t.length >= 2 && t[0].length >= 2 && JSON.stringify(t); })()",
                90,
            )
        )
        text = p.eval("document.body.innerText")  # legends name their metric: "td-s0 (key)"
        first = re.search(r"\((train/[^)]+)\)", text)
        assert first and first[1] == "train/log10_loss", text[:500]
        values = [float(t.replace("\u2212", "-")) for t in ticks[0]]
        assert len(set(values)) == len(values) >= 2 and min(values) < 0, ticks[0]
        p.screenshot(browser.ARTIFACTS / "loss-chart.png")


def test_a_run_opened_from_the_table_keeps_model_training_once_chosen(served):
    """MLflow 3.18 takes the mode from the link's `workflowType`, else from what the browser
    chose last (localStorage `mlflow.workflowType`, GenAI until then): its own run links carry
    no mode, so a run opened from the printed table is in Model-training mode once the
    sidebar's "Model training" was clicked on a page without the parameter (docs/mlflow.md)."""
    uri, base = served
    exp = MlflowClient(uri).get_experiment_by_name("tdrg-gridworld").experiment_id
    (link,) = [url for name, url in ui.links(uri, base) if name == "tdrg-gridworld"]
    with Page(1600, 900) as p:
        p.goto(f"{base}/#/experiments/{exp}/runs")
        p.wait("document.body.innerText.includes('Model training')", 60)
        p.eval(
            "Array.from(document.querySelectorAll('span'))"
            ".find(s => s.innerText && s.innerText.trim() === 'Model training').click()"
        )
        p.wait("localStorage.getItem('mlflow.workflowType_v1') !== null", 20)
        p.wait("location.href.includes('workflowType=machine_learning')", 20)  # MLflow's own
        p.goto("about:blank")  # a fresh load of the link, not a hash change racing MLflow's
        p.goto(link)
        p.wait(f"document.querySelectorAll('{DATA_ROWS}').length >= 4", 90)
        p.eval(
            "Array.from(document.querySelectorAll('a'))"
            ".find(a => a.innerText.trim() === 'td-s0').click()"
        )
        p.wait("location.href.includes('/runs/') && document.body.innerText.includes('td-s0')", 30)
        time.sleep(2)
        text = p.eval("document.body.innerText")
        assert "workflowType" not in p.eval("location.href")  # MLflow's own link
        assert "Model registry" in text and "Judges" not in text  # the model-training sidebar
        p.screenshot(browser.ARTIFACTS / "run-page.png")


def test_the_models_tab_lists_every_training_runs_model(served):
    uri, base = served
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("tdrg-gridworld")
    url = f"{base}/#/experiments/{exp.experiment_id}/models?workflowType=machine_learning"
    names = ["td-s0", "td-s1", "rg-s0", "rg-s1"]
    with Page(1366, 768) as p:
        p.goto(url)
        p.wait(
            "(() => { const t = document.body.innerText; return "
            + " && ".join(f"t.includes({n!r})" for n in names)
            + "; })()",
            90,
        )
        text = p.eval("document.body.innerText")
        assert text.count("Ready") >= 4
        p.screenshot(browser.ARTIFACTS / "models-tab.png")


def _report_frame(p: Page, client: MlflowClient, base: str) -> tuple[int, str]:
    """Open the report run's index.html in MLflow's artifact viewer: the execution context of
    the frame it renders in, and the frame's URL."""
    exp = client.get_experiment_by_name("tdrg-report")
    run = client.search_runs([exp.experiment_id])[0]
    p.goto(f"{base}/#/experiments/{exp.experiment_id}/runs/{run.info.run_id}/artifacts/index.html")
    p.wait("document.querySelector('iframe') !== null", 90)
    child = p.wait(
        "(() => { const f = document.querySelector('iframe'); return f && f.src; })()", 30
    )
    (frame,) = [f for f in p.frames()[1:] if f.get("url", "") == child]
    return p.frame_context(frame["id"]), child


def test_the_report_renders_inside_mlflow(served, tmp_path):
    uri, base = served
    client = MlflowClient(uri)
    (run,) = client.search_runs([client.get_experiment_by_name("tdrg-report").experiment_id])
    with Page(1600, 1000) as p:
        ctx, child = _report_frame(p, client, base)
        assert child.startswith("blob:")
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


def test_report_links_land_where_they_should(served, tmp_path):
    """As a file, a run link of the report (built with `--ui-url` the served UI) opens that
    run's page in Model-training mode; inside MLflow's artifact viewer an in-page anchor
    scrolls its frame to the group it names, the frame staying on the report."""
    uri, base = served
    out = tmp_path / "report"
    assert report(["--uri", uri, "--out", str(out), "--ui-url", base, "--no-mlflow"]) == 0
    client = MlflowClient(uri)
    with Page(1366, 768) as p:
        p.goto((out / "index.html").as_uri())
        p.wait("document.querySelector('a[href*=\"/runs/\"]') !== null", 30)
        href = p.eval(
            "(() => { const a = document.querySelector('a[href*=\"/runs/\"]');"
            " a.removeAttribute('target'); a.click(); return a.href; })()"
        )  # in this tab: the report opens it in a new one
        run_id = re.search(r"/runs/([0-9a-f]{32})", href)[1]
        name = client.get_run(run_id).info.run_name
        p.wait(
            f"document.body.innerText.includes({name!r}) && location.href.includes('/runs/')", 60
        )
        assert p.eval("location.href").startswith(base) and "workflowType=machine_learning" in href
        p.wait("document.body.innerText.includes('Model registry')", 30)  # model-training mode
    with Page(1366, 768) as p:
        ctx, child = _report_frame(p, client, base)
        p.wait("document.querySelector('a[href=\"#figures\"]') !== null", 30, ctx)
        target = p.eval(
            "(() => { const a = document.querySelector('a[href=\"#figures\"]');"
            " const id = decodeURIComponent(a.getAttribute('href').slice(1));"
            " window.scrollTo(0, 0); a.click(); return id; })()",
            ctx,
        )
        top = p.wait(
            f"(() => {{ const r = document.getElementById({target!r}).getBoundingClientRect();"
            " return Math.abs(r.top) < 5 && String(r.top); })()",
            10,
            ctx,
        )
        assert abs(float(top)) < 5
        assert p.eval("location.href", ctx) == child  # scrolled, not navigated


def test_every_training_run_holds_a_model(served):
    import mlflow

    uri, _ = served
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("tdrg-gridworld")
    runs = [r for r in client.search_runs([exp.experiment_id]) if "tdrg.git_commit" in r.data.tags]
    assert len(runs) == 4
    logged = {m.source_run_id: m for m in client.search_logged_models([exp.experiment_id])}
    assert sorted(logged) == sorted(r.info.run_id for r in runs)
    mlflow.set_tracking_uri(uri)
    for r in runs:
        assert [o.model_id for o in r.outputs.model_outputs] == [logged[r.info.run_id].model_id]
        mlflow.pytorch.load_model(f"runs:/{r.info.run_id}/model")
