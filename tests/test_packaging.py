"""A plain (non-editable) install carries its configs: `python -m tdrg.train` works from it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_train_cli import TINY, runs_in

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_installed_package_finds_its_configs_and_trains(tmp_path: Path) -> None:
    site = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(site),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    assert (site / "tdrg" / "conf" / "config.yaml").is_file()
    assert (site / "tdrg" / "conf" / "hydra" / "launcher" / "slurm.yaml").is_file()
    env = {**os.environ, "PYTHONPATH": str(site)}
    work = tmp_path / "elsewhere"
    work.mkdir()

    def py(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, *args], cwd=work, env=env, capture_output=True, text=True, timeout=600
        )

    where = py("-c", "import tdrg.train as t; print(t.__file__, t.CONF_DIR)")
    assert where.stdout.split() == [
        str(site / "tdrg" / "train.py"),
        str(site / "tdrg" / "conf"),
    ], where.stderr
    job = py("-m", "tdrg.train", "env=cartpole", "scale=paper", "--cfg", "job")
    assert job.returncode == 0, job.stderr[-2000:]
    assert "name: cartpole" in job.stdout and "name: paper" in job.stdout
    trained = py("-m", "tdrg.train", *TINY)
    assert trained.returncode == 0, trained.stderr[-2000:]
    assert [r.info.status for r in runs_in(work)] == ["FINISHED"]
    assert (site / "tdrg" / "conf" / "presets.json").is_file()  # what the report matches by
    (run,) = runs_in(work)
    from tdrg import identity

    assert run.data.tags["tdrg.code_version"] == identity.code_version()  # a wheel: no git
