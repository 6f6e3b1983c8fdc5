"""conf/presets.json is every preset as it composes today: the report's data is never stale."""

from __future__ import annotations

import json

import pytest

from tdrg import catalog
from tdrg.run import manifest


@pytest.mark.slow
def test_the_manifest_is_what_the_presets_compose_to() -> None:
    fresh = manifest.build()
    assert manifest.text(fresh) == catalog.MANIFEST.read_text(), (
        "conf/presets.json is stale: run `python -m tdrg.paper --manifest` and commit it"
    )


def test_every_preset_is_in_the_manifest_with_its_methods_and_scales() -> None:
    data = json.loads(catalog.MANIFEST.read_text())
    names = (*catalog.EXPERIMENTS, *catalog.STUDIES, *catalog.BEYOND_EXPERIMENTS)
    assert set(data["presets"]) == set(names)
    assert catalog.preset("td_vs_rg_gridworld")["methods"] == ["td", "rg"]
    assert catalog.preset("td_vs_rg_mountaincar")["seed_base"] == "10"
    gw = catalog.preset_params("td_vs_rg_gridworld", "paper", "rg")
    assert gw["train.steps"] == "30000" and gw["method.name"] == "rg"
    assert catalog.preset_params("td_vs_rg_cartpole", "mid", "td")["train.steps"] == "20000"
    assert catalog.preset_params("td_vs_rg_gridworld", "mid", "td") is None  # no mid preset
    assert catalog.base_params("cartpole", "online", "quick")["setting.name"] == "online"
