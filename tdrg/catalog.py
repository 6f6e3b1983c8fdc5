"""The presets tdrg knows, by name, and their composed configs as data (`conf/presets.json`).

The manifest holds, for every preset at every scale and method, the params its runs log, and
for every env × setting × scale the base config's: what the report matches runs against,
read as data so that reading a store needs neither Hydra nor the training code.
`python -m tdrg.paper --manifest` writes it anew; tests/test_catalog.py fails while it is stale.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

from tdrg.config import SCALES

EXPERIMENTS = (
    "td_vs_rg_gridworld",
    "td_vs_rg_cartpole",
    "td_vs_rg_mountaincar",
    "td_vs_rg_acrobot",
    "gridworld_gamma085",
    "gridworld_online",
    "rg_then_td",
    "cartpole_gamma08",
    "cartpole_online",
    "bsg_gridworld",
)
"""The paper's experiments, in its order: Fig. 2-4 (four envs), 5, 6, 7, 8-9 (Cart Pole), 10, 11."""
STUDIES = ("gridworld_sensitivity",)
"""Presets that are no paper experiment (run on their own: `make gridworld-sensitivity`)."""
BEYOND_EXPERIMENTS = (
    "baird",
    "baird_residual",
    "baird_mlp",
    "baird_gradient_td",
    "baird_emphatic",
    "baird_target",
    "baird_target_c100",
    "target_network",
    "gridworld_slip",
    "gridworld_slip_p02",
    "gridworld_slip_p03",
)
"""Presets beyond the paper, in the order the report draws them."""
SWEPT_WITHIN = {
    "gridworld_slip": ("gridworld_slip_p02", "gridworld_slip_p03"),
    "baird_target": ("baird_target_c100",),
}
"""Presets whose config one setting of another preset's sweep is: `+experiment=gridworld_slip`
sweeps env.slip over 0.1, 0.2, 0.3, and its runs at 0.2 / 0.3 are those presets' runs."""
RUNNABLE = EXPERIMENTS + BEYOND_EXPERIMENTS + STUDIES
"""Every preset `python -m tdrg.paper --only` and a study may name; with no `--only`, the
paper's EXPERIMENTS alone run."""
__all__ = [
    "SCALES",
    "EXPERIMENTS",
    "STUDIES",
    "BEYOND_EXPERIMENTS",
    "SWEPT_WITHIN",
    "RUNNABLE",
    "within",
    "manifest",
    "preset",
]
ENVS = ("gridworld", "cartpole", "mountaincar", "acrobot", "baird")
SETTINGS = ("offline", "online")

MANIFEST = Path(__file__).resolve().parent / "conf" / "presets.json"


def within(experiments: list[str]) -> list[str]:
    """The named presets and those swept within them (a study of `baird_target` also runs
    `baird_target_c100`'s config, so that preset's claims judge its runs too)."""
    return list(
        dict.fromkeys([*experiments, *(w for e in experiments for w in SWEPT_WITHIN.get(e, ()))])
    )


@functools.cache
def manifest() -> dict[str, Any]:
    """The composed presets as data ({} where the file is missing: nothing then matches)."""
    try:
        return json.loads(MANIFEST.read_text())
    except (OSError, ValueError):
        return {}


def preset(name: str) -> dict[str, Any] | None:
    """A preset's methods, default seed base and params per scale and method (None: unknown)."""
    return manifest().get("presets", {}).get(name)


def continuation(name: str) -> str:
    """The method that continues each run of preset `name` from its trained model (`then`:
    rg_then_td's TD), or "" where its runs have no second stage."""
    return str((preset(name) or {}).get("then") or "")


def jobs_per_trial(name: str) -> int:
    """How many jobs one trial of preset `name` makes: one per method and per combination of
    the values it sweeps beside them (0: unknown preset)."""
    p = preset(name)
    if p is None:
        return 0
    n = len(p["methods"])
    for values in p.get("sweep", {}).values():
        n *= len(values)
    return n


def runs_per_trial(name: str) -> int:
    """How many runs one trial of preset `name` makes: each job's run, and its continuation's
    where the preset has one (0: unknown preset)."""
    return jobs_per_trial(name) * (2 if continuation(name) else 1)


def preset_params(name: str, scale: str, method: str) -> dict[str, str] | None:
    """The params a run of preset `name` at `scale` with `method` logs (None: it has none)."""
    p = preset(name)
    return (p or {}).get("params", {}).get(scale, {}).get(method)


def base_params(env: str, setting: str, scale: str) -> dict[str, str] | None:
    """The params of the env's base config in this setting and scale (no preset)."""
    return manifest().get("base", {}).get(f"{env} {setting} {scale}")
