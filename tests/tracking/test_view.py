"""The runs-table view tag: within MLflow's tag limit for every env, its own single numbers
hidden, the comparison's columns kept."""

from __future__ import annotations

import json

import pytest
from mlflow.utils.validation import MAX_EXPERIMENT_TAG_VAL_LENGTH as LIMIT

from tdrg.catalog import ENVS
from tdrg.tracking import view
from tdrg.tracking.names import BAIRD_FINALS, LEGACY_METRICS, TAG_VIEW, VIEW_KEY


@pytest.mark.parametrize("env", [*ENVS, "an_env_tdrg_does_not_know"])
def test_every_envs_view_fits_in_one_mlflow_tag(env: str) -> None:
    text = view.view_tags(env)[TAG_VIEW + VIEW_KEY]
    assert view.TAG_LIMIT == LIMIT and len(text) <= LIMIT
    state = json.loads(text)
    assert state["selectedColumns"] == view.columns(env)
    assert state["compareRunCharts"][0]["metricKey"] == "train/log10_loss"


def test_a_view_hides_its_own_envs_single_numbers_and_not_anothers() -> None:
    def hidden(env: str) -> set[str]:
        cards = json.loads(view.view_tags(env)[TAG_VIEW + VIEW_KEY])["compareRunCharts"]
        return {c["metricKey"] for c in cards if c.get("deleted")}

    baird = {LEGACY_METRICS[k] for k in BAIRD_FINALS}
    assert baird <= hidden("baird") and not baird & hidden("gridworld")
    assert "final/slip_success_rate" in hidden("gridworld") - hidden("baird")
    assert "final/probe_terminal_above" in hidden("cartpole") - hidden("acrobot")


def test_past_the_limit_the_last_hidden_charts_are_left_out(monkeypatch) -> None:
    monkeypatch.setattr(view, "TAG_LIMIT", 8000)
    text = view.view_tags("gridworld")[TAG_VIEW + VIEW_KEY]
    assert len(text) <= 8000
    keys = [c["metricKey"] for c in json.loads(text)["compareRunCharts"]]
    assert keys[:3] == ["train/log10_loss", "eval/reward", "train/loss"]
