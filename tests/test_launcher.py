"""The tdrg Hydra launcher: ensembles give the one-by-one numbers, one job folder and run each."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from tests.test_train_cli import TINY, cli, runs_in


def histories(cwd: Path) -> dict[str, list[float]]:
    client = MlflowClient(f"sqlite:///{cwd}/mlruns/mlflow.db")
    return {
        r.info.run_name: [m.value for m in client.get_metric_history(r.info.run_id, "loss")]
        for r in runs_in(cwd)
    }


@pytest.mark.slow
def test_ensembles_match_one_by_one_and_keep_one_job_per_run(tmp_path: Path) -> None:
    args = ["-m", "method=td,rg", "seed=range(3)", *TINY, "train.steps=200", "train.log_every=20"]
    out = {}
    for mode in ("always", "never"):
        cwd = tmp_path / mode
        cwd.mkdir()
        res = cli(cwd, *args, f"hydra.launcher.ensembles={mode}")
        assert res.returncode == 0, res.stderr[-3000:]
        out[mode] = histories(cwd)
        runs = runs_in(cwd)
        assert len(runs) == 6 and {r.info.status for r in runs} == {"FINISHED"}
        assert len({r.data.tags["tdrg.sweep"] for r in runs}) == 1
        (sweep,) = (cwd / "multirun").iterdir()
        for num in range(6):
            assert (sweep / str(num) / ".hydra" / "config.yaml").exists()
        assert {r.data.tags["tdrg.output_dir"] for r in runs} == {
            str(sweep / str(n)) for n in range(6)
        }
    assert out["always"].keys() == out["never"].keys()
    for name, h in out["always"].items():
        np.testing.assert_allclose(h, out["never"][name], rtol=1e-5, err_msg=name)


@pytest.mark.slow
def test_in_process_launch_and_a_bad_job_among_good_ones(tmp_path: Path) -> None:
    res = cli(tmp_path, "-m", "hydra.launcher.n_jobs=1", "gamma=0.9,1.0", *TINY)
    assert res.returncode != 0
    assert "gamma must be in [0, 1), got 1.0" in res.stderr.strip().splitlines()[-1]
    runs = runs_in(tmp_path)
    assert [r.data.params["gamma"] for r in runs] == ["0.9"] and runs[0].info.status == "FINISHED"
