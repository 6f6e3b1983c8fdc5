"""A run's files: tables, figures, and the model with what rebuilds it (`model/`)."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

import torch

from tdrg.evaluation.figures import save


def log_outputs(tr: Any, fin: Any, net: torch.nn.Module, in_dim: int, cfg: Any) -> None:
    """Write `fin`'s tables and figures and the trained model into the run `tr`."""
    with tempfile.TemporaryDirectory() as d:
        for rel, df in fin.tables.items():
            path = Path(d) / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            if rel.endswith(".parquet"):
                df.to_parquet(path, index=False)
            else:
                df.to_csv(path, index=False)
            tr.artifact(path, str(Path(rel).parent))
        for rel, fig in fin.figures.items():
            path = save(fig, Path(d) / rel)
            tr.artifact(path, str(Path(rel).parent))
        torch.save({k: v.cpu() for k, v in net.state_dict().items()}, Path(d) / "state_dict.pt")
        spec = {
            "in_dim": in_dim,
            "hidden": list(cfg.train.hidden),
            "n_actions": int(net[-1].out_features),
            "dtype": cfg.train.dtype,
            "env": cfg.env.name,
            "encoding": cfg.env.encoding,
            "obs_scale": cfg.env.obs_scale,
            "builder": "tdrg.training.qnet.mlp",
        }
        (Path(d) / "model.json").write_text(json.dumps(spec, indent=2))
        tr.artifact(Path(d) / "state_dict.pt", "model")
        tr.artifact(Path(d) / "model.json", "model")
