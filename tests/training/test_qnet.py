"""The Q-network's initialisation depends on the trial seed alone."""

from __future__ import annotations

import torch

from tdrg.training.qnet import build_qnet, fingerprint


def test_same_seed_same_parameters_and_fingerprint() -> None:
    a = build_qnet(15, [8, 8], 4, seed=3, dtype=torch.float32)
    torch.manual_seed(999)  # the global RNG state must not matter
    b = build_qnet(15, [8, 8], 4, seed=3, dtype=torch.float32)
    assert fingerprint(a) == fingerprint(b)
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)


def test_different_seed_or_update_changes_the_fingerprint() -> None:
    a = build_qnet(15, [8, 8], 4, seed=3, dtype=torch.float32)
    assert fingerprint(a) != fingerprint(build_qnet(15, [8, 8], 4, seed=4, dtype=torch.float32))
    before = fingerprint(a)
    with torch.no_grad():
        next(a.parameters())[0, 0] += 1e-3
    assert fingerprint(a) != before


def test_shape_and_global_rng_left_alone() -> None:
    state = torch.random.get_rng_state()
    net = build_qnet(6, [512, 1024, 1024], 3, seed=0, dtype=torch.float64)
    assert torch.equal(state, torch.random.get_rng_state())
    assert net(torch.zeros(2, 6, dtype=torch.float64)).shape == (2, 3)
    assert sum(p.numel() for p in net.parameters()) == (
        6 * 512 + 512 + 512 * 1024 + 1024 + 1024 * 1024 + 1024 + 1024 * 3 + 3
    )
