"""The report and the MLflow UI on one tiny real store (the real CLI at toy sizes): slow."""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tdrg import tracking
from tdrg.report import claims, figures, groups, query
from tdrg.report.__main__ import main
from tdrg.tracking.names import sqlite_path
from tests import forkrun

from . import browser, tiny_store

pytestmark = pytest.mark.slow


@pytest.fixture(scope="session")
def store(tmp_path_factory) -> str:
    """The tiny store, plus one FAILED run that the report must leave out and list."""
    uri = tiny_store.build(tmp_path_factory.mktemp("tiny-store"))
    c = MlflowClient(uri)
    exp = c.get_experiment_by_name("tdrg-gridworld").experiment_id
    rid = c.create_run(
        exp,
        run_name="gridworld-rg-broken",
        tags={
            "tdrg.experiment": "td_vs_rg_gridworld",
            "tdrg.scale": "quick",
            "tdrg.status_reason": "FloatingPointError: diverged",
        },
    ).info.run_id
    c.set_terminated(rid, "FAILED")
    return uri


@pytest.fixture(scope="session")
def report(store, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report") / "report"
    assert main(["--uri", store, "--out", str(out)]) == 0
    return out


def test_bulk_read_equals_history_on_a_real_run(store):
    s = query.load(store, ["td_vs_rg_cartpole"])
    client = MlflowClient(store)
    rid = s.runs.loc[s.runs["status"] == "FINISHED", "run_id"].iloc[0]
    keys = [c[8:] for c in s.runs.columns if c.startswith("metrics.")]
    assert "V_pT" in keys and "loss" in keys
    for key in keys:  # the report's (legacy) names; the store's are tracking.metric_name's
        want = client.get_metric_history(rid, tracking.metric_name(key))
        got = s.history(rid, key)
        assert len(got[0]) == len({m.step for m in want}), key
        for m in want:
            v = got[1][list(got[0]).index(m.step)]
            assert (v != v and m.value != m.value) or v == m.value, key


def test_a_presets_runs_stay_its_own_where_another_preset_shares_the_config(store):
    """rg_then_td's first phase is td_vs_rg_gridworld's RG config, seed for seed: pooled, the
    same computations would count twice, and the continued runs would lose their preset."""
    tagged = {}
    for g in groups.groups(query.load(store)):
        tags = set(g.runs[f"tags.{tracking.TAG_EXPERIMENT}"].dropna())
        assert len(tags) == 1, (g.key, tags)  # every run here is a preset's
        assert set(g.experiments) <= tags, (g.key, g.experiments, tags)
        tagged.setdefault(tags.pop(), []).append(g)
    (grid,) = tagged["td_vs_rg_gridworld"]
    assert len(grid.runs) == 4  # 2 TD + 2 RG, rg_then_td's RG run not among them
    then = tagged["rg_then_td"]
    assert sorted(g.fields["stage"] for g in then) == ["first", "second"]
    assert [len(g.runs) for g in then] == [1, 1]


def test_every_figure_and_claim(report):
    for name in figures.FIGURES:
        assert (report / f"{name}.png").stat().st_size > 5000, name
    html = (report / "index.html").read_text()
    # B4, the Bellman loss against the value error, draws the tiny store's Grid World runs
    assert (report / "B4.png").stat().st_size > 5000 and "alt='B4'" in html
    assert re.search(r"<b>B4\.</b> [1-9]\d* Grid World runs", html)
    for c in claims.load():
        assert c.id in html
    assert "not run" in html and "+experiment=td_vs_rg_mountaincar" in html  # with its command
    assert "gridworld-rg-broken" in html and "FloatingPointError: diverged" in html
    assert "quick scale" in html
    # every in-page link has its target (scrolled to by script: MLflow's sandboxed viewer
    # refuses `#id` navigation), every run link is absolute and opens in model-training mode
    ids = set(re.findall(r"id='([^']+)'", html))
    targets = set(re.findall(r"href='#([^']+)'", html))
    assert targets <= ids, sorted(targets - ids)[:3]  # this toy store judges no claim
    run_links = re.findall(r"href='(http[^']*/runs/[^']*)'", html)
    assert run_links and all(u.endswith("?workflowType=machine_learning") for u in run_links)
    assert "scrollIntoView" in html


def test_figures_reflect_the_data(store, tmp_path, monkeypatch):
    drawn = {}
    monkeypatch.setattr(figures, "_save", lambda fig, path: drawn.__setitem__(path.stem, fig))
    s = query.load(store)
    fin = s.runs[s.runs["status"] == "FINISHED"]
    exp_runs = {e: (r, "g") for e, r in fin.groupby("tags.tdrg.experiment")}
    figures.f2(s, exp_runs, tmp_path / "F2.png")
    ax = drawn["F2"].axes[0]  # Grid World: per method a mean curve (n = its trials), a line per run
    labels = [line.get_label() for line in ax.get_lines()]
    assert sorted(x for x in labels if not x.startswith("_")) == ["RG mean (n=2)", "TD mean (n=2)"]
    assert len(labels) == 2 * (2 + 1)
    figures.f7(s, exp_runs, tmp_path / "F7.png")
    assert "1 trial" in drawn["F7"]._suptitle.get_text()
    figures.f8(s, exp_runs, tmp_path / "F8.png")
    pts = drawn["F8"].axes[0].collections
    assert sum(len(p.get_offsets()) for p in pts) == 2 * 2 * 3  # 2 methods x 2 trials x 3 sets


def test_rebuild_is_idempotent(store, report, tmp_path):
    again = tmp_path / "again"
    assert main(["--uri", store, "--out", str(again)]) == 0
    files = [f for f in report.rglob("*") if f.is_file()]
    assert any(f.parent.parent.name == "groups" for f in files)  # the per-group figures
    for f in files:
        rel = f.relative_to(report)
        assert f.read_bytes() == (again / rel).read_bytes(), str(rel)
    c = MlflowClient(store)
    exp = c.get_experiment_by_name(query.REPORT_EXPERIMENT)
    runs = c.search_runs([exp.experiment_id])
    assert len(runs) == 1  # the same report reuses its run
    names = {a.path for a in c.list_artifacts(runs[0].info.run_id)}
    assert {"index.html", "F4.png"} <= names


def test_clear_line_on_empty_store_or_unknown_experiment(tmp_path, store):
    r = forkrun.run(
        "tdrg.report",
        ["--uri", f"sqlite:///{tmp_path}/none.db", "--out", str(tmp_path / "o")],
        tmp_path,
    )
    assert r.returncode == 1 and "Traceback" not in r.stderr and len(r.stderr.splitlines()) == 1
    args = ["--uri", store, "--experiment", "nope", "--out", str(tmp_path / "o")]
    r = forkrun.run("tdrg.report", args, tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr and "nope" in r.stderr


def test_index_html_in_chromium(report, tmp_path):
    probe = report / "_probe.html"
    probe.write_text(
        "<iframe id=f src='index.html' style='width:1400px;height:900px'></iframe><script>"
        "const f=document.getElementById('f');"
        "f.onload=()=>{const d=f.contentDocument;"
        "const imgs=[...d.images];const ok=imgs.filter(i=>i.complete&&i.naturalWidth>0).length;"
        "const t=d.getElementById('verdict-table'),u=d.getElementById('not-run-table');"
        "const n=(t?t.tBodies[0].rows.length:-1)+(u?u.tBodies[0].rows.length:0);"
        "document.body.insertAdjacentHTML('beforeend',`<pre id=r>IMAGES ${ok}/${imgs.length} "
        "ROWS ${n}</pre>`)};</script>"
    )
    out = browser.dom(probe.as_uri())
    probe.unlink()
    found = re.search(r"IMAGES (\d+)/(\d+) ROWS (-?\d+)", out)
    assert found, f"the probe page did not report (chromium output: {out[-300:]!r})"
    ok, n, rows = map(int, found.groups())
    named = (report / "index.html").read_text().count("<img ")
    assert named >= len(figures.FIGURES), "the page lacks a paper figure"
    assert ok == n == named, f"{ok} of {n} images loaded, the page names {named}"
    assert rows >= len(claims.load()), "the verdict and not-run tables lack rows"
    browser.screenshot((report / "index.html").as_uri(), tmp_path / "report-index.png")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_mlflow_ui_lists_the_runs(store, tmp_path):
    browser.chromium()
    port = _free_port()
    mlflow = str(Path(sys.executable).with_name("mlflow"))
    ui = subprocess.Popen(
        [mlflow, "ui", "--backend-store-uri", store, "--host", "127.0.0.1", "--port", str(port)],
        env={**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"},  # no job runner
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        import urllib.request

        for _ in range(120):
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=1)
                break
            except OSError:
                time.sleep(0.5)
        c = MlflowClient(store)
        exp = c.get_experiment_by_name("tdrg-cartpole")
        assert exp.tags.get("mlflow.experimentKind") == "custom_model_development"
        run = c.search_runs([exp.experiment_id], "tags.`tdrg.experiment` = 'td_vs_rg_cartpole'")[0]
        assert run.data.tags["mlflow.source.git.commit"] and run.inputs.dataset_inputs
        from tdrg.report import ui as ui_links

        links = dict(ui_links.links(store, f"http://127.0.0.1:{port}"))
        url = links["tdrg-cartpole"]  # the printed link: the comparison's view, runs unnested
        page = browser.dom(url, budget_ms=20000)
        assert run.info.run_name in page, "the runs table does not list the runs"
        browser.screenshot(url, tmp_path / "mlflow-ui-runs.png", size="1400,900", budget_ms=20000)
    finally:
        ui.terminate()
        ui.wait(timeout=20)
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_a_report_over_a_read_only_store_is_written_and_says_it_was_not_logged(store, tmp_path):
    """Issue 35: a reader on a read-only store (here a copy, its folder and database immutable)
    gets its report, exit 0, and one line saying the report was not logged as a run; no
    traceback, and the store is left as it was."""
    src = sqlite_path(store)
    ro = tmp_path / "ro"
    ro.mkdir()
    shutil.copy(src, ro / "mlflow.db")
    before = (ro / "mlflow.db").read_bytes()
    if subprocess.run(["chattr", "+i", str(ro / "mlflow.db"), str(ro)]).returncode != 0:
        pytest.skip("chattr +i is refused here")
    try:
        args = ["--uri", f"sqlite:///{ro / 'mlflow.db'}", "--out", str(tmp_path / "o")]
        r = forkrun.run("tdrg.report", args, tmp_path)
    finally:
        subprocess.run(["chattr", "-i", str(ro / "mlflow.db"), str(ro)], check=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    said = [x for x in r.stderr.splitlines() if x.startswith("tdrg.report: not logged as a run")]
    assert len(said) == 1 and "cannot write in folder" in said[0]
    assert (tmp_path / "o" / "index.html").is_file()
    assert (ro / "mlflow.db").read_bytes() == before
