"""The offline dataset of a run: Grid World's product set or the paper's random play, cached."""

from __future__ import annotations

import gymnasium

from tdrg.config import DataConfig, EnvConfig
from tdrg.data.cache import cached
from tdrg.data.transitions import Transitions
from tdrg.envs.base import PaperEnv


def load_transitions(env_cfg: EnvConfig, data_cfg: DataConfig, env: PaperEnv) -> Transitions:
    """The paper's dataset for this env (random-play datasets come from the on-disk cache)."""
    if env_cfg.name == "gridworld":
        from tdrg.data.grid_dataset import grid_dataset

        return grid_dataset(env)  # type: ignore[arg-type]

    from tdrg.data.random_play import random_play

    exact = bool(data_cfg.exact_math) and env_cfg.name == "acrobot"
    spec = {
        "env": env_cfg.name,
        "seed": data_cfg.seed,
        "episodes": data_cfg.episodes,
        "exact_math": exact,
        "gymnasium": gymnasium.__version__,
    }
    label = f"{env_cfg.name}-s{data_cfg.seed}-e{data_cfg.episodes}" + ("-exact" if exact else "")

    def build() -> dict:
        t = random_play(
            env_cfg.name, data_cfg.seed, data_cfg.episodes, exact_math=exact, progress=True
        )
        return t.arrays()

    arrays, _ = cached(data_cfg.cache_dir, label, spec, build)
    return Transitions(**arrays)
