"""Hydra's stock submitit launchers (docs/cluster.md): a real local sweep, and the SLURM
options a cluster user sets, composed without a cluster."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from tests.test_train_cli import TINY, cli, runs_in

SLURM_OPTIONS = (
    "partition",
    "timeout_min",
    "cpus_per_task",
    "gpus_per_node",
    "tasks_per_node",
    "mem_gb",
    "array_parallelism",
)
"""The options docs/cluster.md tells a cluster user to set."""


def launcher_cfg(tmp_path: Path, *overrides: str) -> dict:
    out = cli(tmp_path, *overrides, "--cfg", "hydra")
    assert out.returncode == 0, out.stderr[-3000:]
    return yaml.safe_load(out.stdout)["hydra"]["launcher"]


def test_stock_submitit_slurm_composes_with_the_documented_options(tmp_path: Path) -> None:
    cfg = launcher_cfg(
        tmp_path,
        "hydra/launcher=submitit_slurm",
        "hydra.launcher.partition=gpu",
        "hydra.launcher.timeout_min=720",
        "hydra.launcher.array_parallelism=8",
    )
    assert cfg["_target_"].endswith("submitit_launcher.SlurmLauncher")
    assert set(SLURM_OPTIONS) <= set(cfg)
    assert (cfg["partition"], cfg["timeout_min"], cfg["array_parallelism"]) == ("gpu", 720, 8)


def test_tdrg_slurm_defaults_give_each_job_one_gpu(tmp_path: Path) -> None:
    cfg = launcher_cfg(tmp_path, "hydra/launcher=slurm", "hydra.launcher.mem_gb=32")
    assert cfg["_target_"].endswith("submitit_launcher.SlurmLauncher")
    assert {k: cfg[k] for k in SLURM_OPTIONS} == {
        "partition": None,
        "timeout_min": 240,
        "cpus_per_task": 2,
        "gpus_per_node": 1,
        "tasks_per_node": 1,
        "mem_gb": 32,
        "array_parallelism": 64,
    }
    assert cfg["submitit_folder"] == "${hydra.sweep.dir}/.submitit/%j"


@pytest.mark.slow
def test_submitit_local_sweep_gives_each_job_its_folder_log_and_run(tmp_path: Path) -> None:
    """Each job runs in its own process (the task is pickled); every job still sees the
    sweep's id, its own job folder and log, and the sweep's progress counter."""
    out = cli(tmp_path, "-m", "hydra/launcher=submitit_local", "method=td,rg", *TINY)
    assert out.returncode == 0, out.stderr[-3000:]
    runs = runs_in(tmp_path)
    assert sorted(r.info.run_name for r in runs) == [
        "rg-s0",
        "td-s0",
    ]
    assert {r.info.status for r in runs} == {"FINISHED"}
    sweep_ids = {r.data.tags["tdrg.sweep"] for r in runs}
    assert len(sweep_ids) == 1 and sweep_ids.pop().startswith("sweep-")
    (sweep,) = (tmp_path / "multirun").iterdir()
    by_dir = {r.data.tags["tdrg.output_dir"]: r.info.run_name for r in runs}
    assert set(by_dir) == {str(sweep / "0"), str(sweep / "1")}
    for job_dir, name in by_dir.items():
        assert (Path(job_dir) / ".hydra" / "config.yaml").exists()
        log = (Path(job_dir) / "train.log").read_text()
        assert f"{name}: final loss" in log
        assert not any(f"{o}: final loss" in log for o in set(by_dir.values()) - {name})
    assert len((sweep / ".tdrg-finished").read_text().splitlines()) == 2
    job_logs = sorted((sweep / ".submitit").glob("*/*_0_log.out"))
    assert len(job_logs) == 2  # submitit's own per-job stdout, with the progress line
    progress = [ln for f in job_logs for ln in f.read_text().splitlines() if "[tdrg.sweep]" in ln]
    counts = sorted(ln.split("] - [")[1].split("]")[0] for ln in progress)
    # the sweep's size (an env var set in the parent) reached both jobs; two jobs ending in
    # the same instant may both read the counter at 2
    assert len(counts) == 2 and counts[1] == "2/2" and counts[0] in ("1/2", "2/2")
