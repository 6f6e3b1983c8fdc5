"""The paper's random-play datasets, built once and kept in the on-disk cache."""

from __future__ import annotations

import gymnasium

from tdrg.config import ConfigError, DataConfig
from tdrg.data.cache import cached
from tdrg.data.transitions import Transitions


def random_play_dataset(env_name: str, data: DataConfig, exact_math: bool = False) -> Transitions:
    """The first `data.episodes` random-play episodes of `env_name` under seed `data.seed`."""
    if data.episodes <= 0:
        raise ConfigError(f"data.episodes must be positive, got {data.episodes}")
    if data.seed < 0:
        raise ConfigError(f"data.seed must be non-negative, got {data.seed}")
    from tdrg.data.random_play import random_play

    spec = {
        "env": env_name,
        "seed": data.seed,
        "episodes": data.episodes,
        "exact_math": exact_math,
        "gymnasium": gymnasium.__version__,
    }
    label = f"{env_name}-s{data.seed}-e{data.episodes}" + ("-exact" if exact_math else "")

    def build() -> dict:
        t = random_play(env_name, data.seed, data.episodes, exact_math=exact_math, progress=True)
        return t.arrays()

    arrays, _ = cached(data.cache_dir, label, spec, build)
    return Transitions(**arrays)
