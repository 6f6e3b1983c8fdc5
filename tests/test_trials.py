"""`trials=K`: one job trains K seeds stacked and writes the K runs training alone would."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from tdrg.tracking.names import metric_name
from tests.test_train_cli import TINY, cli, runs_in

SHORT = [
    "train.steps=200",
    "train.log_every=20",
    "eval.every=50",
    "eval.draws=1",
    "train.dtype=float64",
]
SHOWN = ("loss", "reward", "V_O", "V_s0", "V_s14")


def by_name(cwd: Path) -> dict[str, object]:
    return {r.info.run_name: r for r in runs_in(cwd)}


def results(metrics: dict) -> set[str]:
    return {k for k in metrics if not k.startswith("system/")}


def history(cwd: Path, run_id: str, key: str) -> list[float]:
    client = MlflowClient(f"sqlite:///{cwd}/mlruns/mlflow.db")
    return [m.value for m in client.get_metric_history(run_id, metric_name(key) or key)]


def artifacts(cwd: Path, run_id: str, path: str | None = None) -> set[str]:
    client = MlflowClient(f"sqlite:///{cwd}/mlruns/mlflow.db")
    out: set[str] = set()
    for f in client.list_artifacts(run_id, path):
        out |= artifacts(cwd, run_id, f.path) if f.is_dir else {f.path}
    return out


@pytest.mark.slow
def test_four_stacked_trials_write_the_runs_of_four_single_runs(tmp_path: Path) -> None:
    """The quick Grid World preset (paper width), shortened: stacked = alone within rounding.
    In float64, where 200 RG steps keep rounding far below the tolerance on any kernels; in
    float32 only one step is promised (tests/training/test_ensemble.py)."""
    stacked, alone = tmp_path / "stacked", tmp_path / "alone"
    stacked.mkdir(), alone.mkdir()
    res = cli(stacked, "method=rg", "trials=4", "train.progress=false", *SHORT)
    assert res.returncode == 0, res.stderr[-3000:]
    res = cli(alone, "-m", "method=rg", "seed=range(4)", "train.progress=false", *SHORT)
    assert res.returncode == 0, res.stderr[-3000:]
    a, b = by_name(stacked), by_name(alone)
    assert sorted(a) == sorted(b) == [f"rg-s{i}" for i in range(4)]
    assert len({r.data.tags["tdrg.output_dir"] for r in a.values()}) == 1  # one job
    assert sorted(r.data.tags["tdrg.stacked"] for r in a.values()) == ["1/4", "2/4", "3/4", "4/4"]
    for name, ra in a.items():
        rb = b[name]
        assert ra.info.status == rb.info.status == "FINISHED"
        assert results(ra.data.metrics) == results(rb.data.metrics)
        assert ra.data.params == rb.data.params  # trials=1 and its own seed, as alone
        assert artifacts(stacked, ra.info.run_id) == artifacts(alone, rb.info.run_id)
        for key in SHOWN:
            ha, hb = history(stacked, ra.info.run_id, key), history(alone, rb.info.run_id, key)
            assert len(ha) == len(hb) > 1
            np.testing.assert_allclose(ha, hb, rtol=1e-9, atol=1e-12, err_msg=f"{name} {key}")
        assert ra.data.tags["tdrg.regime"] == rb.data.tags["tdrg.regime"]


@pytest.mark.slow
def test_eighty_stacked_trials_at_a_tiny_size(tmp_path: Path) -> None:
    args = ["trials=80", "eval.every=0", "eval.draws=0", "eval.figures=1"]
    res = cli(tmp_path, "method=td", *args, *TINY)
    assert res.returncode == 0, res.stderr[-3000:]
    runs = runs_in(tmp_path)
    assert len(runs) == 80 and {r.info.status for r in runs} == {"FINISHED"}
    assert sorted(int(r.data.params["seed"]) for r in runs) == list(range(80))
    assert len({r.data.params["init_fingerprint"] for r in runs}) == 80
