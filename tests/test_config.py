"""Composition of conf/ through Hydra's compose API, and the range checks."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig
from omegaconf.errors import ConfigAttributeError, ValidationError

from tdrg.config import Config, ConfigError, flatten, register, to_config
from tdrg.train import CONF_DIR

register()


def composed(*overrides: str) -> DictConfig:
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize(
    ("env", "gamma", "steps", "hidden"),
    [
        ("gridworld", 0.95, 20000, [512, 1024, 1024]),
        ("cartpole", 0.87, 2000, [64, 128, 128]),
        ("mountaincar", 0.93, 2000, [64, 128, 128]),
        ("acrobot", 0.98, 2000, [64, 128, 128]),
    ],
)
def test_quick_defaults_per_env(env: str, gamma: float, steps: int, hidden: list[int]) -> None:
    cfg = to_config(composed(f"env={env}"))
    assert isinstance(cfg, Config)
    assert (cfg.env.name, cfg.gamma, cfg.train.steps, list(cfg.train.hidden)) == (
        env,
        gamma,
        steps,
        hidden,
    )
    assert cfg.scale.name == "quick" and cfg.setting.name == "offline"


@pytest.mark.parametrize(
    ("env", "steps", "lr", "decay", "seed", "episodes"),
    [
        ("gridworld", 30000, 1e-4, 0.85, None, None),
        ("cartpole", 50000, 1e-5, 0.75, 100, 100),
        ("mountaincar", 50000, 1e-5, 0.75, 550, 3),
        ("acrobot", 50000, 1e-5, 0.75, 190, 10),
    ],
)
def test_paper_scale_is_the_paper(env, steps, lr, decay, seed, episodes) -> None:
    cfg = to_config(composed(f"env={env}", "scale=paper"))
    assert (cfg.train.steps, cfg.train.lr, cfg.train.lr_decay, cfg.train.lr_decay_every) == (
        steps,
        lr,
        decay,
        3000,
    )
    assert list(cfg.train.hidden) == [512, 1024, 1024]
    assert not cfg.env.obs_scale
    if seed is not None:
        assert (cfg.data.seed, cfg.data.episodes) == (seed, episodes)
    # the paper's data: Acrobot's correctly rounded math (13771), not the local libm's size
    assert cfg.data.exact_math == (env == "acrobot")
    assert flatten(cfg)["data.exact_math"] == str(env == "acrobot")


def test_quick_acrobot_keeps_libm_math() -> None:
    assert not to_config(composed("env=acrobot")).data.exact_math
    assert to_config(composed("env=acrobot", "data.exact_math=true")).data.exact_math


def test_probe_defaults_to_the_dataset_and_logs_both() -> None:
    cfg = to_config(composed("env=cartpole"))
    assert (cfg.probe.episodes, cfg.probe.log_both, cfg.eval.probe_episodes) == (
        "dataset",
        True,
        100,
    )
    assert to_config(composed("env=cartpole", "probe.episodes=fresh")).probe.episodes == "fresh"


def test_gamma_override_and_methods() -> None:
    cfg = to_config(composed("gamma=0.85", "method=residual", "method.phi=0.25"))
    assert cfg.gamma == 0.85 and cfg.env.gamma == 0.95
    assert (cfg.method.name, cfg.method.phi) == ("residual", 0.25)
    assert to_config(composed("method=bsg")).method.name == "bsg"


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("gamma=1.0", r"gamma must be in \[0, 1\), got 1.0"),
        ("gamma=-0.1", r"gamma must be in \[0, 1\)"),
        ("train.steps=-5", "train.steps must be positive, got -5"),
        ("train.steps=0", "train.steps must be positive"),
        ("method.phi=2", r"method.phi must be in \[0, 1\], got 2.0"),
        ("device=tpu", "unknown device 'tpu'"),
        ("method.terminal=zero", "unknown method.terminal 'zero'"),
        ("train.lr_decay=1.5", r"train.lr_decay must be in \(0, 1\]"),
        ("threads=0", "threads must be positive"),
        ("probe.episodes=train", "unknown probe.episodes 'train'"),
        ("eval.probe_episodes=-1", "eval.probe_episodes must be non-negative"),
        ("probe.episodes=fresh eval.probe_episodes=0", "probe.episodes=fresh needs"),
        ("setting=online env.slip=0.2", "env.slip=0.2 is offline only"),
    ],
)
def test_out_of_range_values_fail_with_one_line(override: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        to_config(composed(*override.split()))
    assert "\n" not in str(info.value)


def test_unknown_keys_and_wrong_types_fail_at_composition() -> None:
    with pytest.raises(Exception) as info:
        composed("train.stepz=3")
    assert isinstance(info.value.__cause__, ConfigAttributeError)
    with pytest.raises(Exception) as info:
        composed("seed=abc")
    assert isinstance(info.value.__cause__, ValidationError)


def test_flatten_gives_dotted_params() -> None:
    flat = flatten(to_config(composed("env=cartpole")))
    assert flat["env.name"] == "cartpole"
    assert flat["gamma"] == "0.87"
    assert flat["train.hidden"] == "[64, 128, 128]"
    assert flat["data.seed"] == "100"


def test_online_presets_and_checks() -> None:
    grid = to_config(composed("setting=online"))
    assert (grid.setting.batch_size, grid.setting.buffer_size, grid.train.lr) == (16, 30000, 5e-4)
    assert grid.setting.epsilon == 0.2
    cart = to_config(composed("setting=online", "env=cartpole", "scale=paper"))
    assert (cart.setting.batch_size, cart.setting.buffer_size) == (1024, 50000)
    with pytest.raises(ConfigError, match=r"setting.epsilon must be in \[0, 1\]"):
        to_config(composed("setting=online", "setting.epsilon=1.5"))
    with pytest.raises(Exception, match="online_mountaincar_quick"):
        composed("setting=online", "env=mountaincar")


@pytest.mark.parametrize(
    ("setting", "scale", "uri", "on"),
    [
        (None, "quick", "sqlite:///mlruns/mlflow.db", False),  # a laptop's minutes-long run
        (None, "paper", "sqlite:///mlruns/mlflow.db", True),
        (None, "mid", "sqlite:///mlruns/mlflow.db", True),
        (None, "quick", "http://127.0.0.1:5000", True),  # a server: a cluster's runs
        (True, "quick", "sqlite:///mlruns/mlflow.db", True),
        (False, "paper", "http://127.0.0.1:5000", False),
    ],
)
def test_system_metrics_are_off_on_quick_local_runs_unless_set(setting, scale, uri, on) -> None:
    from tdrg.config import TrackingConfig, system_metrics_on

    assert system_metrics_on(TrackingConfig(uri=uri, system_metrics=setting), scale) is on
