"""A real run records every name docs/mlflow.md promises, and runs are reproducible."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient

from tdrg.config import register, to_config
from tdrg.run.job import run
from tdrg.train import CONF_DIR

DOC = Path(__file__).resolve().parent.parent / "docs" / "mlflow.md"
register()


def config(tmp_path: Path, *overrides: str):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        d = compose(
            config_name="config",
            overrides=[
                f"tracking.uri=sqlite:///{tmp_path}/mlruns/mlflow.db",
                f"tracking.artifact_root={tmp_path}/mlruns/artifacts",
                "train.progress=false",
                "train.hidden=[16,16]",
                "train.steps=40",
                "train.log_every=10",
                "eval.every=20",
                "eval.episodes=3",
                "eval.draws=2",
                "eval.alphas=[0,0.1]",
                "eval.probe_episodes=5",
                *overrides,
            ],
        )
    return to_config(d)


def documented(section: str) -> list[tuple[str, str]]:
    """(backticked name, rest of row) for each row of a table under `## section`."""
    text = DOC.read_text().split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in text.splitlines():
        if line.startswith("| `"):
            first, rest = line[1:].split("|", 1)
            rows += [(name, rest) for name in re.findall(r"`([^`]+)`", first)]
    return rows


def walk(client: MlflowClient, run_id: str, path: str | None = None) -> set[str]:
    out: set[str] = set()
    for f in client.list_artifacts(run_id, path):
        out |= walk(client, run_id, f.path) if f.is_dir else {f.path}
    return out


@pytest.mark.parametrize(
    ("env", "setting"), [("gridworld", "offline"), ("cartpole", "offline"), ("gridworld", "online")]
)
def test_a_run_logs_every_documented_name(tmp_path: Path, env: str, setting: str) -> None:
    extra = ["setting.batch_size=8", "setting.warmup=10"] if setting == "online" else []
    cfg = config(tmp_path, f"env={env}", f"setting={setting}", *extra)
    (result,) = run(cfg)
    client = MlflowClient(cfg.tracking.uri)
    r = client.get_run(result["run_id"])
    assert r.info.status == "FINISHED"
    for name, when in documented("Metrics (step = training step unless said)"):
        if (
            ("Grid World" in when and env != "gridworld")
            or ("Cart Pole" in when and env != "cartpole")
            or (when.strip().startswith("online") and setting != "online")
            or ("env=baird" in when and env != "baird")
            or "env.slip" in when  # these runs have no slip
        ):
            continue
        key = name.replace("{ii}", "00")
        assert key in r.data.metrics, f"documented metric {key} missing"
    for name, when in documented("Params"):
        if "only with" in when:  # conditional params (init.from_run): tests/test_experiments.py
            continue
        assert name in r.data.params, f"documented param {name} missing"
    for tag in (
        "tdrg.sweep",
        "tdrg.git_commit",
        "tdrg.regime",
        "mlflow.user",
        "mlflow.note.content",
    ):
        assert tag in r.data.tags
    assert r.data.tags["tdrg.process.run_key"]
    assert not [t for t in r.data.tags if t.startswith(("tdrg.pid", "tdrg.host", "tdrg.heart"))]
    assert r.info.run_name == ("td-s0" if setting == "offline" else "td-s0-online")
    files = walk(client, result["run_id"])
    for name, when in documented("Artifacts"):
        if name == "error.txt" or ("classic" in when and env == "gridworld"):
            continue
        if name.startswith("figures/"):
            if env == "gridworld":
                assert any(f.startswith("figures/policy_values_step") for f in files)
            continue
        assert name in files, f"documented artifact {name} missing"
    assert not [k for k in r.data.metrics if "robust" in k]  # a table and a figure, not a metric
    assert {"tables/robustness.csv", "figures/robustness.png"} <= files


def test_same_config_and_seed_give_the_same_numbers(tmp_path: Path) -> None:
    (a,) = run(config(tmp_path / "a", "method=rg"))
    (b,) = run(config(tmp_path / "b", "method=rg"))
    ca = MlflowClient(f"sqlite:///{tmp_path}/a/mlruns/mlflow.db")
    cb = MlflowClient(f"sqlite:///{tmp_path}/b/mlruns/mlflow.db")
    for key in ("train/loss", "eval/reward", "values/V_s14"):
        ha = [(m.step, m.value) for m in ca.get_metric_history(a["run_id"], key)]
        hb = [(m.step, m.value) for m in cb.get_metric_history(b["run_id"], key)]
        assert ha == hb and len(ha) > 1
    assert a["init_fingerprint"] == b["init_fingerprint"]


def test_the_logged_model_loads_and_gives_the_runs_values(tmp_path: Path) -> None:
    """`mlflow.pytorch.load_model("runs:/<id>/model")` gives the net whose max Q per Grid World
    cell is the run's last `values/V_s{ii}`, and a run started from it loads the same weights."""
    import mlflow
    import torch

    from tdrg.run import registry

    cfg = config(tmp_path, "method=rg")
    (result,) = run(cfg)
    mlflow.set_tracking_uri(cfg.tracking.uri)
    net = mlflow.pytorch.load_model(f"runs:/{result['run_id']}/model")
    world = registry.make_env(cfg.env)
    states = world.features(world.as_states(np.arange(world.n_states)))
    cells = torch.as_tensor(states, dtype=torch.float32)
    with torch.no_grad():
        v = net(cells).max(dim=1).values.numpy()
    client = MlflowClient(cfg.tracking.uri)
    logged = [
        client.get_metric_history(result["run_id"], f"values/V_s{c:02d}")[-1].value
        for c in range(world.n_states)
    ]
    np.testing.assert_allclose(v, logged, rtol=0, atol=1e-6)
    (child,) = run(config(tmp_path, "method=td", f"init.from_run={result['run_id']}"))
    parent = client.get_run(result["run_id"]).data.tags["tdrg.final_fingerprint"]
    assert client.get_run(child["run_id"]).data.params["init.parent_fingerprint"] == parent
