"""Write `conf/presets.json` (tdrg/catalog.py): every preset composed as its runs would be.

Composition is Hydra's and the config's (the run layer's tools); the report only reads the
result, so a preset edited today is a data change the freshness test shows, never a silent
change in which stored runs match."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from tdrg import catalog


def _compose(overrides: list[str], hydra: bool = False) -> Any:
    from hydra import compose, initialize_config_dir

    from tdrg.config import register
    from tdrg.train import CONF_DIR

    register()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=overrides, return_hydra_config=hydra)


def _params(overrides: list[str]) -> dict[str, str] | None:
    """The params a run of this config logs (None: it does not compose at this scale)."""
    from omegaconf import open_dict

    from tdrg.config import flatten, to_config
    from tdrg.tracking.params import applicable

    try:
        d = _compose(overrides)
        with open_dict(d):
            d.pop("hydra", None)
        return applicable(flatten(to_config(d)))
    except Exception:  # this preset has no such scale (mid: offline Cart Pole only)
        return None


def _methods(d: Any) -> list[str]:
    swept = d.hydra.sweeper.params.get("method") if d.hydra.sweeper.get("params") else None
    return str(swept).split(",") if swept else [str(d.method.name)]


def _sweep(d: Any) -> dict[str, list[str]]:
    """The preset's own sweep beside its methods and seeds (e.g. `method.target_period`), each
    key with its values: every trial runs once per method and combination of these."""
    params = d.hydra.sweeper.get("params") or {}
    return {str(k): str(v).split(",") for k, v in params.items() if k not in ("method", "seed")}


def build() -> dict[str, Any]:
    """Every preset (paper, studies, beyond) × scale × method, and every base config."""
    presets: dict[str, Any] = {}
    for name in (*catalog.EXPERIMENTS, *catalog.STUDIES, *catalog.BEYOND_EXPERIMENTS):
        d = _compose([f"+experiment={name}"], hydra=True)
        methods = _methods(d)
        params: dict[str, dict[str, dict[str, str]]] = {}
        for scale in catalog.SCALES:
            for m in methods:
                p = _params([f"+experiment={name}", f"scale={scale}", f"method={m}"])
                if p is not None:
                    params.setdefault(scale, {})[m] = p
        presets[name] = {
            "methods": methods,
            "sweep": _sweep(d),
            "seed_base": str(d.experiment.seed_base),
            "trials": {k: int(v) for k, v in d.experiment.trials.items()},
            "stack": int(d.trials),
            "then": str(d.then.method or ""),
            "params": params,
        }
    base: dict[str, dict[str, str]] = {}
    for env in catalog.ENVS:
        for setting in catalog.SETTINGS:
            for scale in catalog.SCALES:
                p = _params([f"env={env}", f"setting={setting}", f"scale={scale}"])
                if p is not None:
                    base[f"{env} {setting} {scale}"] = p
    return {"presets": presets, "base": base}


def text(data: dict[str, Any]) -> str:
    return json.dumps(data, sort_keys=True, indent=1) + "\n"


def write(path: Path = catalog.MANIFEST) -> Path:
    path.write_text(text(build()))
    return path
