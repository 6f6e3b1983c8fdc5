"""Which envs exist: a name → factory table that configs are checked against."""

from __future__ import annotations

from collections.abc import Callable

from tdrg.config import ConfigError, EnvConfig
from tdrg.envs.base import PaperEnv

EnvFactory = Callable[[EnvConfig], PaperEnv]


def _gridworld(cfg: EnvConfig) -> PaperEnv:
    from tdrg.envs.gridworld import GridWorld

    return GridWorld(layout=tuple(cfg.layout), encoding=cfg.encoding)


def _classic(cfg: EnvConfig) -> PaperEnv:
    from tdrg.envs.classic import make_classic

    return make_classic(cfg.name, obs_scale=cfg.obs_scale)


_FACTORIES: dict[str, EnvFactory] = {
    "gridworld": _gridworld,
    "cartpole": _classic,
    "mountaincar": _classic,
    "acrobot": _classic,
}


def register_env(name: str, factory: EnvFactory) -> None:
    """Make `env=<name>` (env.name) buildable; `factory(EnvConfig)` returns the PaperEnv."""
    _FACTORIES[name] = factory


def env_names() -> tuple[str, ...]:
    """Registered env names, in registration order."""
    return tuple(_FACTORIES)


def make_env(cfg: EnvConfig) -> PaperEnv:
    """The PaperEnv for `cfg.name` with its encoding / observation-scaling options."""
    try:
        factory = _FACTORIES[cfg.name]
    except KeyError:
        raise ConfigError(
            f"unknown env {cfg.name!r}; choose one of: {', '.join(env_names())}"
        ) from None
    try:
        return factory(cfg)
    except ValueError as e:
        raise ConfigError(f"env: {e}") from e
