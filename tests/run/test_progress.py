"""Sweep progress: the job count, one line per finished job with a count and ETA, bars only
where they cannot garble each other."""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from tdrg import handover
from tdrg.run import progress


def test_count_jobs_multiplies_the_sweeps() -> None:
    assert progress.count_jobs(["method=td,rg", "seed=range(5)", "train.steps=10"]) == 10
    assert progress.count_jobs(["seed=range(0,80,8)"]) == 10
    assert progress.count_jobs(["gamma=0.9"]) == 1
    assert progress.count_jobs(["seed=interval(0,1)"]) is None  # not the basic sweeper's


def test_command_line_overrides_replace_the_presets_sweep() -> None:
    params = {"method": "td,rg", "seed": "range(0,8,1)"}
    assert progress.sweep_overrides(params, ["seed=range(2)", "+x=1"]) == [
        "method=td,rg",
        "seed=range(2)",
        "+x=1",
    ]


def test_each_finished_job_logs_its_count_and_eta(
    tmp_path: Path, monkeypatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setenv(handover.VAR, json.dumps({"jobs": 4, "start": 0.0}))
    with caplog.at_level(logging.INFO, logger="tdrg.sweep"):
        progress.job_done(str(tmp_path), ["a FINISHED"])
        progress.job_done(str(tmp_path), ["b FINISHED", "b2 FINISHED"])
    lines = [r.getMessage() for r in caplog.records]
    assert lines[0].startswith("[1/4] a FINISHED | ") and "ETA" in lines[0]
    assert lines[1].startswith("[2/4] b FINISHED") and lines[2].startswith("[2/4] b2 FINISHED")
    assert len((tmp_path / progress.COUNTER).read_text().splitlines()) == 2


def test_jobs_kept_from_an_earlier_command_count_as_done_but_not_towards_the_rate(
    tmp_path: Path, monkeypatch, caplog: pytest.LogCaptureFixture
) -> None:
    """A resumed sweep of 10 jobs, 4 kept in no time, then 1 trained in 100 s: 5 left at
    100 s each is 500 s, not the 5 × 20 s that counting the kept ones would say."""
    monkeypatch.setenv(handover.VAR, json.dumps({"jobs": 10, "start": time.time() - 100.0}))
    with caplog.at_level(logging.INFO, logger="tdrg.sweep"):
        for i in range(4):
            progress.job_done(str(tmp_path), [f"k{i} FINISHED"], kept=True)
        progress.job_done(str(tmp_path), ["t FINISHED"])
    lines = [r.getMessage() for r in caplog.records]
    assert all(line.endswith("ETA ?") for line in lines[:4])  # nothing trained yet: no rate
    assert lines[4].startswith("[5/10] t FINISHED")
    eta = lines[4].rsplit("ETA ", 1)[1]
    assert eta in ("8:20", "8:21")  # 500 s


def test_a_kept_run_says_so_in_its_line() -> None:
    s = {"name": "td-s0", "final_loss": 1e-3, "final_reward": 0.95, "regime": "good"}
    s |= {"train_seconds": 10.0, "eval_seconds": 2.0}
    assert progress.summary_line(s) == "td-s0 FINISHED loss 0.001 reward 0.95 regime good 12.0 s"
    assert progress.summary_line(s | {"kept": True}).endswith("12.0 s, kept")


def hydra_cfg(mode: str, target: str, n_jobs: int | None = None):
    launcher = {"_target_": target} | ({"n_jobs": n_jobs} if n_jobs is not None else {})
    return OmegaConf.create({"mode": mode, "launcher": launcher})


def test_bars_only_for_a_single_run_or_a_sequential_sweep() -> None:
    joblib = "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"
    basic = "hydra._internal.core_plugins.basic_launcher.BasicLauncher"
    assert progress.bars_allowed(None)
    assert progress.bars_allowed(hydra_cfg("RunMode.RUN", joblib, -1))
    assert not progress.bars_allowed(hydra_cfg("RunMode.MULTIRUN", joblib, -1))
    assert progress.bars_allowed(hydra_cfg("RunMode.MULTIRUN", joblib, 1))
    assert progress.bars_allowed(hydra_cfg("RunMode.MULTIRUN", basic))
