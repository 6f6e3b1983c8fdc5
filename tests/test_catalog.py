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


def test_make_beyond_quick_trains_every_experiment_a_beyond_claim_reads() -> None:
    """Every claim beyond the paper (figure B...) reads runs that `make beyond-quick` trains:
    a preset of its BEYOND list, one swept within one, or the Grid World seeds it ends with."""
    from pathlib import Path

    from tdrg.report import claims

    make = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    (line,) = [ln for ln in make.splitlines() if ln.startswith("BEYOND :=")]
    trained = set(line.split(":=")[1].split())
    trained |= {w for e in trained for w in catalog.SWEPT_WITHIN.get(e, ())}
    assert "+experiment=td_vs_rg_gridworld scale=quick" in make.split("beyond-quick:")[1]
    trained.add("td_vs_rg_gridworld")
    beyond = [c for c in claims.load() if c.figure.startswith("B")]
    assert len(beyond) > 20
    assert {c.experiment for c in beyond} <= trained
    assert trained - {"td_vs_rg_gridworld"} <= set(catalog.BEYOND_EXPERIMENTS)
