"""Bounds before work (tdrg/run/bounds.py): the size of a job's networks, and a job refused
when they cannot fit."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from tdrg.config import Config, ConfigError, TrainConfig
from tdrg.run import bounds
from tdrg.training.qnet import build_qnet


@pytest.mark.parametrize("hidden", [[8], [16, 16], [64, 128, 128]])
def test_n_params_counts_the_real_networks_parameters(hidden: list[int]) -> None:
    net = build_qnet(7, hidden, 3, 0, torch.float32)
    assert bounds.n_params(7, hidden, 3) == sum(p.numel() for p in net.parameters())


def test_a_job_is_refused_only_when_its_networks_exceed_the_free_memory(monkeypatch) -> None:
    cfg = replace(Config(), trials=10, train=replace(TrainConfig(), hidden=[100]))
    per_trial = bounds.n_params(4, [100], 2) * bounds.NET_COPIES * 4
    monkeypatch.setattr(bounds, "free_bytes", lambda device: 10 * per_trial)
    bounds.check_fits(cfg, 4, 2, torch.device("cpu"), torch.float32)  # exactly fits
    with pytest.raises(ConfigError, match=r"trials=11 needs about .* GiB .*11 × 702 params"):
        bounds.check_fits(replace(cfg, trials=11), 4, 2, torch.device("cpu"), torch.float32)
    bounds.check_fits(replace(cfg, trials=20), 4, 2, torch.device("cpu"), torch.float16)
