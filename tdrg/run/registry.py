"""Which envs exist, and what each is wired to: its factory, its dataset, its measurements.

Env classes (tdrg/envs) know their dynamics, rewards and facts; the data and evaluation
layers know how to build a dataset and what to measure. This table, above all of them, puts
the three together by env name, and configs are checked against it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdrg.config import Config, ConfigError, DataConfig, EnvConfig
from tdrg.data.baird_dataset import baird_dataset
from tdrg.data.grid_dataset import grid_dataset, slip_dataset
from tdrg.data.offline import random_play_dataset
from tdrg.data.transitions import Transitions
from tdrg.envs.baird import N_STATES, Baird
from tdrg.envs.base import PaperEnv
from tdrg.envs.classic import make_classic
from tdrg.envs.gridworld import GridWorld
from tdrg.evaluation.measurements import GridCells, Measurement, TerminalProbe, ValueSnapshots
from tdrg.evaluation.pbe import ProjectedBellmanError
from tdrg.evaluation.slip import SlipRollouts
from tdrg.evaluation.terminal_share import TerminalShare
from tdrg.evaluation.weights import WeightGrowth

SLIP_EPISODES = 1000
"""Grid World with slip: stochastic episodes of the greedy policy's success rate."""
EnvFactory = Callable[[EnvConfig], PaperEnv]
DatasetBuilder = Callable[[Any, DataConfig], Transitions]
"""(env, data config) -> the env's offline dataset (ConfigError if `data` cannot define one)."""
MeasurementsBuilder = Callable[[Any, Config], list[Measurement]]
"""(env, run config) -> the extra measurements the evaluator calls at every point and the end."""


@dataclass(frozen=True)
class EnvEntry:
    """What `env=<name>` is wired to."""

    make: EnvFactory
    dataset: DatasetBuilder | None = None
    """None: the env has no offline dataset (online only)."""
    measurements: MeasurementsBuilder | None = None
    """None: no measurements beyond the evaluator's own."""
    second_next: bool = False
    """Its dataset can draw a second, independent next state per sample (method=rg_ds)."""


def _gridworld(cfg: EnvConfig) -> PaperEnv:
    return GridWorld(layout=tuple(cfg.layout), encoding=cfg.encoding, slip=cfg.slip)


def _grid_data(env: GridWorld, data: DataConfig) -> Transitions:
    """Every (cell, action) once (the paper), or `data.samples` sampled next states each under
    the slip: the samples of one (cell, action) are the draws double sampling pairs."""
    if env.slip > 0:
        return slip_dataset(env, data.samples, data.seed)
    return grid_dataset(env)


def _classic(cfg: EnvConfig) -> PaperEnv:
    return make_classic(cfg.name, obs_scale=cfg.obs_scale)


def _baird(cfg: EnvConfig) -> PaperEnv:
    return Baird(encoding=cfg.encoding)


def _baird_weights(env: Baird, cfg: Config) -> list[Measurement]:
    """Weight norm, its growth, and the value error against the true values (all 0); for a
    linear Q on the classic features, the projected Bellman error too."""
    true_q = np.zeros((N_STATES, env.n_actions))
    out: list[Measurement] = [WeightGrowth(env, true_q)]
    if env.linear_features and cfg.model.name == "linear":
        out.append(
            ProjectedBellmanError(env, baird_dataset(), cfg.gamma, cfg.method.terminal, true_q)
        )
    return out


def _grid_cells(env: GridWorld, cfg: Config) -> list[Measurement]:
    """Per-cell values, V* distance, policy agreement, pictures, goal reached."""
    horizon = cfg.eval.horizon or env.horizon
    cells: list[Measurement] = [
        GridCells(env, cfg.gamma, cfg.method.terminal, horizon),
        TerminalShare(env, cfg.gamma, cfg.method.terminal),
    ]
    if env.slip > 0:  # the dataset again (deterministic): the model TD trains on
        data = _grid_data(env, cfg.data) if cfg.setting.name == "offline" else None
        cells.append(SlipRollouts(env, cfg.gamma, SLIP_EPISODES, horizon, data))
    return cells


def _random_play(env: Any, data: DataConfig) -> Transitions:
    """The paper's random play: `data.episodes` episodes under seed `data.seed`, cached."""
    return random_play_dataset(env.name, data, exact_math=data.exact_math and env.exact_math)


def _snapshots(env: Any, cfg: Config) -> list[Measurement]:
    """Value snapshots over the dataset's states."""
    return [ValueSnapshots()]


def _snapshots_and_probe(env: Any, cfg: Config) -> list[Measurement]:
    """Value snapshots and the paper's terminal-value probe (Cart Pole)."""
    probe = TerminalProbe(env, cfg.gamma, cfg.probe, cfg.eval.probe_episodes)
    return [*_snapshots(env, cfg), probe]


_ENTRIES: dict[str, EnvEntry] = {
    "gridworld": EnvEntry(_gridworld, _grid_data, _grid_cells, second_next=True),
    "cartpole": EnvEntry(_classic, _random_play, _snapshots_and_probe),
    "mountaincar": EnvEntry(_classic, _random_play, _snapshots),
    "acrobot": EnvEntry(_classic, _random_play, _snapshots),
    "baird": EnvEntry(_baird, lambda env, data: baird_dataset(), _baird_weights),
}


def register_env(
    name: str,
    factory: EnvFactory,
    dataset: DatasetBuilder | None = None,
    measurements: MeasurementsBuilder | None = None,
    second_next: bool = False,
) -> None:
    """Make `env=<name>` (env.name) buildable: `factory(EnvConfig)` returns the PaperEnv,
    `dataset(env, DataConfig)` its offline data, `measurements(env, Config)` its extras;
    `second_next`: its dataset honours `data.second_next` (method=rg_ds)."""
    _ENTRIES[name] = EnvEntry(factory, dataset, measurements, second_next)


def env_names() -> tuple[str, ...]:
    """Registered env names, in registration order."""
    return tuple(_ENTRIES)


def _entry(name: str) -> EnvEntry:
    try:
        return _ENTRIES[name]
    except KeyError:
        raise ConfigError(
            f"unknown env {name!r}; choose one of: {', '.join(env_names())}"
        ) from None


def make_env(cfg: EnvConfig) -> PaperEnv:
    """The PaperEnv for `cfg.name` with its encoding / observation-scaling options."""
    factory = _entry(cfg.name).make
    try:
        return factory(cfg)
    except ValueError as e:
        raise ConfigError(f"env: {e}") from e


def dataset(env: PaperEnv, data: DataConfig) -> Transitions:
    """The paper's offline dataset of `env` (ConfigError if it has none or `data` is bad)."""
    entry = _entry(env.name)
    if entry.dataset is None:
        raise ConfigError(f"env {env.name!r} has no offline dataset; use setting=online")
    if data.second_next and not entry.second_next:
        raise ConfigError(
            f"method=rg_ds needs a second, independent next state per sample; env={env.name}'s "
            "dataset cannot draw one (env=gridworld can)"
        )
    return entry.dataset(env, data)


def measurements(env: PaperEnv, cfg: Config) -> list[Measurement]:
    """The extra measurements of a run of `cfg` on `env`, in the order they are registered."""
    build = _entry(env.name).measurements
    return [] if build is None else build(env, cfg)
