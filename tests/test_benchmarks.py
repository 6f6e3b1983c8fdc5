"""The benchmark scripts still run and print their tables (tiny sizes; speed is not tested)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests import forkrun

ROOT = Path(__file__).resolve().parent.parent


def script(name: str, *args: str, cwd: Path) -> str:
    """`python benchmarks/NAME ARGS` in `cwd` (forked from a warm interpreter: the commands it
    times start fresh interpreters of their own); its stdout."""
    out = forkrun.run(str(ROOT / "benchmarks" / name), list(args), cwd, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


@pytest.mark.slow
def test_train_speed_prints_the_step_table_and_compares_both_sweeps(tmp_path: Path) -> None:
    table = ["--envs", "gridworld", "--scales", "quick", "--steps", "1"]
    sweep = ["--sweep-trials", "1", "--sweep-steps", "10"]
    text = script("train_speed.py", *table, *sweep, cwd=tmp_path)
    rows = [line.split() for line in text.splitlines() if line.startswith("gridworld")]
    ways = {(r[2], r[5]) for r in rows}
    for method in ("td", "rg"):
        assert {(method, w) for w in ("two-pass", "joined", "tdrg", "stacked4")} <= ways
    assert all(float(r[6]) > 0 and float(r[-2]) > 0 for r in rows)  # trial-steps/s, x floor
    assert "copy bandwidth" in text and "memory floor 36 B/param" in text
    lines = {line.split()[0] for line in text.splitlines() if line.split()}
    assert {"two-pass", "joined", "tdrg"} <= lines  # the three sweeps' rows
    assert "compared with the strongest plain way" in text
    assert "same regime label: 2 of 2 runs" in text


@pytest.mark.slow
def test_fixed_cost_prints_the_single_run_and_the_cost_of_one_more_run(tmp_path: Path) -> None:
    text = script("fixed_cost.py", "--steps", "2", "--small", "1", "--large", "2", cwd=tmp_path)
    rows = {
        line.rsplit(None, 1)[0]: float(line.rsplit(None, 1)[1])
        for line in text.splitlines()[2:]
        if line.strip()
    }
    assert set(rows) == {
        "single run, fresh process",
        "sweep of 1 runs, one worker",
        "sweep of 2 runs, one worker",
        "one more run in a sweep",
        "worker start (imports, store)",
    }
    assert rows["single run, fresh process"] > 0 and rows["sweep of 2 runs, one worker"] > 0
    assert rows["one more run in a sweep"] == pytest.approx(
        rows["sweep of 2 runs, one worker"] - rows["sweep of 1 runs, one worker"], abs=0.02
    )


@pytest.mark.slow
def test_gpu_check_smoke_runs_every_path_on_the_cpu(tmp_path: Path) -> None:
    text = script("gpu_check.py", "--smoke", "--steps", "20", "--time-steps", "2", cwd=tmp_path)
    assert "CPU (smoke run)" in text
    assert "3. paper-scale Grid World study stacked: K=8" in text and "min a job" in text


@pytest.mark.slow
def test_midscale_search_tables_a_real_cartpole_sweep(tmp_path: Path) -> None:
    from tests.report import tiny_store

    uri = tiny_store.build(tmp_path / "store", {"td_vs_rg_cartpole": ["experiment.trials.quick=3"]})
    text = script("midscale_search.py", "--uri", uri, "--env", "cartpole", "--pairs", cwd=tmp_path)
    (row,) = [line for line in text.splitlines() if line.startswith("| hidden=")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "10-12"  # the preset's held-out seeds
    td_wins, rg_wins, ties = (int(x) for x in cells[5].split(" / "))
    assert td_wins + rg_wins + ties == 3
    assert float(cells[9]) > 0  # TD's median final loss
    good, bad = cells[10].removesuffix(" of 3").split(" / ")
    assert 0 <= int(good) <= 3 and 0 <= int(bad) <= 3
    pairs = [line.split("|")[1].strip() for line in text.splitlines() if line[:3] == "| 1"]
    assert pairs == ["10", "11", "12"]  # --pairs: one line per seed


@pytest.mark.slow
def test_server_load_keeps_every_point_through_a_postgres_restart(tmp_path: Path) -> None:
    """A small server_load.py: 2 jobs into a real tracking server over a real PostgreSQL
    cluster, the database restarted once half the runs exist (issue 35)."""
    from tdrg.tracking import postgres

    if not postgres.installed():
        pytest.skip(f"PostgreSQL is not installed: {postgres.INSTALL}")
    cells = tmp_path / "cells.json"
    args = ["--n", "2", "--backends", "postgres", "--restart", "yes", "--steps", "100"]
    text = script("server_load.py", *args, "--json", str(cells), cwd=tmp_path)
    assert text.splitlines()[1].split()[:4] == ["backend", "N", "restart", "runs"]
    (cell,) = json.loads(cells.read_text())
    assert cell["backend"] == "postgres" and cell["restart"] and cell["outage_s"] > 0
    assert cell["runs"] == cell["finished"] == 2 and cell["running"] == 0
    assert cell["points"] == cell["expected"] > 0 and cell["lost"] == 0 and cell["dup"] == 0
    assert cell["failed_jobs"] == 0 and cell["probe_ok"] > 0, cell
    assert "the reference run, trained alone, holds" in text
