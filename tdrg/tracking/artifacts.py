"""A run's files: tables, figures, the robustness curve, and the trained net as an MLflow
logged model (`runs:/<id>/model`), plus the run's one-line outcome (its description)."""

from __future__ import annotations

import json
import math
import re
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd
import torch
from matplotlib.figure import Figure

from tdrg.evaluation.figures import save
from tdrg.tracking.names import TAG_NOTE

ROBUSTNESS_TABLE = "tables/robustness.csv"
ROBUSTNESS_FIGURE = "figures/robustness.png"


def log_outputs(tr: Any, fin: Any, net: torch.nn.Module, in_dim: int, cfg: Any) -> str | None:
    """Write `fin`'s tables and figures, the robustness figure, the trained model and the
    run's outcome line into the run `tr`; the logged model's id (None: spooled)."""
    figures = dict(fin.figures)
    if ROBUSTNESS_TABLE in fin.tables:
        figures[ROBUSTNESS_FIGURE] = robustness_figure(fin.tables[ROBUSTNESS_TABLE])
    with tempfile.TemporaryDirectory() as d:
        for rel, df in fin.tables.items():
            path = Path(d) / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            if rel.endswith(".parquet"):
                df.to_parquet(path, index=False)
            else:
                df.to_csv(path, index=False)
            tr.artifact(path, str(Path(rel).parent))
        for rel, fig in figures.items():
            path = save(fig, Path(d) / rel)
            tr.artifact(path, str(Path(rel).parent))
        model_id = log_model(tr, net, in_dim, cfg, Path(d) / "mlflow-model")
    tr.set_tags({TAG_NOTE: outcome(cfg, fin)})
    return model_id


def model_spec(net: torch.nn.Module, in_dim: int, cfg: Any) -> dict[str, Any]:
    """What rebuilds the net and reads its input (`model/model.json`, and the MLmodel's
    metadata)."""
    return {
        "in_dim": in_dim,
        "hidden": list(cfg.train.hidden),
        "n_actions": int(net[-1].out_features),
        "dtype": cfg.train.dtype,
        "env": cfg.env.name,
        "encoding": cfg.env.encoding,
        "obs_scale": cfg.env.obs_scale,
        "builder": "tdrg.training.qnet.mlp",
    }


def log_model(tr: Any, net: torch.nn.Module, in_dim: int, cfg: Any, where: Path) -> str | None:
    """The trained net as the run's MLflow logged model `model` (tdrg/tracking/models.py:
    signature features → Q-values, the net's spec as metadata and `model.json`, the config's
    numbers-defining params and the run's identity tags); its id (None: spooled)."""
    import mlflow.pytorch
    from mlflow.models import infer_signature

    cpu = _cpu_copy(net)
    x = torch.zeros(2, in_dim, dtype=next(cpu.parameters()).dtype)
    with torch.no_grad():
        y = cpu(x)
    spec = model_spec(net, in_dim, cfg)
    mlflow.pytorch.save_model(
        cpu,
        str(where),
        signature=infer_signature(x.numpy(), y.numpy()),
        input_example=x.numpy(),
        pip_requirements=[f"torch=={torch.__version__.split('+')[0]}"],
        metadata={"tdrg": spec},
    )
    (where / "model.json").write_text(json.dumps(spec, indent=2))
    params = {
        "env": cfg.env.name,
        "method": cfg.method.name,
        "gamma": f"{cfg.gamma:g}",
        "setting": cfg.setting.name,
        "seed": str(cfg.seed),
        "hidden": ",".join(str(h) for h in cfg.train.hidden),
        "steps": str(cfg.train.steps),
    }
    tags = {k: v for k, v in tr.identity().items() if v}
    return tr.model(where, int(cfg.train.steps), params, tags)


def _cpu_copy(net: torch.nn.Module) -> torch.nn.Module:
    """The net on the CPU, in eval mode, without touching the trained one."""
    import copy

    return copy.deepcopy(net).to("cpu").eval()


def robustness_figure(curve: pd.DataFrame) -> Figure:
    """Mean reward (and each draw) against the noise scale alpha (symlog axis: alpha 0 is the
    trained net)."""
    fig = Figure(figsize=(5.0, 3.2))
    ax = fig.add_axes((0.14, 0.17, 0.82, 0.72))
    for _, d in curve.groupby("draw"):
        ax.plot(d["alpha"], d["reward"], color="0.75", lw=0.8, marker=".", ms=3)
    mean = curve.groupby("alpha", sort=True)["reward"].mean()
    ax.plot(mean.index, mean.values, color="C0", lw=2, marker="o", ms=4, label="mean")
    positive = [a for a in mean.index if a > 0]
    ax.set_xscale("symlog", linthresh=min(positive) if positive else 1e-4)
    ax.set_xlabel("alpha (noise scale on the parameters)")
    ax.set_ylabel("reward")
    ax.set_title("robustness: reward of θ + α·ε", fontsize=10)
    ax.legend(fontsize=8, frameon=False)
    return fig


def outcome(cfg: Any, fin: Any) -> str:
    """The run's outcome in one line (its MLflow description)."""
    m = fin.metrics
    loss = m.get("final_loss", math.nan)
    log10 = f"{math.log10(loss):.2f}" if loss > 0 else "n/a"
    parts = [
        f"{cfg.method.name} seed {cfg.seed}, γ {cfg.gamma:g}, {cfg.setting.name}:",
        f"final reward {m.get('final_reward', math.nan):.4g},",
        f"log10 loss {log10},",
        f"regime {fin.regime}",
    ]
    if "goal_reached" in m:
        parts[-1] += ","
        parts.append("goal reached" if m["goal_reached"] == 1 else "goal not reached")
    line = " ".join(parts)
    notes = [n for n in (cfg.scale.note, experiment_note(cfg.experiment, cfg.scale.name)) if n]
    return line + ("\n\n" + "; ".join(notes) if notes else "")


def experiment_note(experiment: Any, scale: str) -> str:
    """The experiment's note, true for the trials this sweep trains (`experiment.trials`):
    "8 of the paper's 80 trials" becomes "2 of ..." when the demo trains 2."""
    note, trials = experiment.note, dict(experiment.trials).get(scale)
    if not note or trials is None:
        return note
    fixed = TRIALS_OF_PAPER.sub(lambda m: f"{trials} of the paper's {m.group(2)} trials", note)
    if fixed == note and str(trials) not in note:
        fixed += f" (this sweep: {trials} trials)"
    return f"{experiment.name}: {fixed}"


TRIALS_OF_PAPER = re.compile(r"\b(\d+) of the paper's (\d+) trials")
