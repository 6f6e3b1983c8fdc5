"""Build the configured paper environment."""

from __future__ import annotations

from tdrg.config import ENVS, EnvConfig
from tdrg.envs.base import PaperEnv


def make_env(cfg: EnvConfig) -> PaperEnv:
    """The PaperEnv for `cfg.name` with its encoding / observation-scaling options."""
    if cfg.name == "gridworld":
        from tdrg.envs.gridworld import GridWorld

        return GridWorld(layout=tuple(cfg.layout), encoding=cfg.encoding)
    if cfg.name in ENVS:
        from tdrg.envs.classic import make_classic

        return make_classic(cfg.name, obs_scale=cfg.obs_scale)
    raise ValueError(f"unknown env {cfg.name!r}; choose one of: {', '.join(ENVS)}")
