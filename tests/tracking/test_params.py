"""Which config keys a run logs as params (tdrg/tracking/params.py), on composed configs."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import open_dict

from tdrg.config import flatten, register, to_config
from tdrg.tracking.params import applicable
from tdrg.train import CONF_DIR


def flat(*overrides: str) -> dict[str, str]:
    register()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        d = compose(config_name="config", overrides=list(overrides))
    with open_dict(d):
        d.pop("hydra", None)
    return flatten(to_config(d))


def test_machine_settings_duplicates_and_notes_are_not_params() -> None:
    full = flat("+experiment=td_vs_rg_gridworld")
    p = applicable(full)
    assert len(full) >= 60 and len(p) <= len(full) // 2
    for key in p:
        assert not key.startswith(("tracking.", "checkpoint.", "experiment.", "then.")), key
        assert key not in ("data.cache_dir", "device", "threads", "env.gamma", "scale.note")
    assert p["gamma"] == full["gamma"] and p["seed"] == full["seed"]


@pytest.mark.parametrize(
    ("overrides", "absent", "present"),
    [
        (["method=td"], ["method.phi", "setting.epsilon", "probe.episodes"], ["env.layout"]),
        (["method=residual"], [], ["method.phi"]),
        (["setting=online"], [], ["setting.epsilon", "setting.batch_size"]),
        (["env=cartpole"], ["env.layout", "env.encoding"], ["probe.episodes", "data.seed"]),
    ],
)
def test_a_key_is_a_param_only_where_it_applies(overrides, absent, present) -> None:
    p = applicable(flat(*overrides))
    assert not [k for k in absent if k in p]
    assert all(k in p for k in present), [k for k in present if k not in p]


def test_settings_that_do_not_change_the_numbers_do_not_change_the_params() -> None:
    a = applicable(flat("checkpoint.every=7", "tracking.retry_seconds=3", "threads=2"))
    assert a == applicable(flat())


def test_implementation_switches_are_params_only_where_set_off_their_default() -> None:
    """Issue 34: the run page listed train.fused_adam, train.tf32 ... on every run."""
    from tdrg.tracking.params import IMPLEMENTATION

    defaults = flat()
    assert {k: defaults[k] for k in IMPLEMENTATION} == IMPLEMENTATION  # the config's defaults
    assert not set(IMPLEMENTATION) & set(applicable(defaults))
    p = applicable(flat("train.fused_adam=false", "train.plain_layout=joined"))
    assert p["train.fused_adam"] == "False" and p["train.plain_layout"] == "joined"
    assert "train.tf32" not in p
