"""Offline full-batch training: determinism, logging cadence, divergence."""

from __future__ import annotations

import pytest
import torch

from tdrg.config import TrainConfig
from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.transitions import distinct
from tdrg.envs.gridworld import GridWorld
from tdrg.training.gradients import method_weights
from tdrg.training.loop import DivergedError, DivergenceGuard
from tdrg.training.offline import OfflineProblem
from tdrg.training.qnet import build_qnet
from tests.training.helpers import train_offline

CPU = torch.device("cpu")


def small_cfg(**kw) -> TrainConfig:
    base = dict(
        steps=60,
        lr=1e-3,
        lr_decay=0.5,
        lr_decay_every=25,
        hidden=[16, 16],
        log_every=10,
        progress=False,
    )
    return TrainConfig(**{**base, **kw})


def setup(method: str = "td", terminal: str = "bootstrap", dtype=torch.float32):
    env = GridWorld()
    problem = OfflineProblem.build(distinct(grid_dataset(env)), env, 0.95, terminal, CPU, dtype)
    net = build_qnet(env.feature_dim, [16, 16], env.n_actions, seed=1, dtype=dtype)
    return net, problem, method_weights(method)


@pytest.mark.parametrize("method", ["td", "rg"])
def test_same_config_same_bits(method: str) -> None:
    torch.set_num_threads(1)
    results = []
    for _ in range(2):
        net, problem, w = setup(method)
        logs: list[tuple[int, float, float]] = []
        final = train_offline(
            net, problem, w, small_cfg(), CPU, on_log=lambda *a, L=logs: L.append(a)
        )
        results.append((final, logs, [p.detach().clone() for p in net.parameters()]))
    (f1, l1, p1), (f2, l2, p2) = results
    assert f1 == f2 and l1 == l2
    assert all(torch.equal(a, b) for a, b in zip(p1, p2, strict=True))


def test_logging_cadence_schedule_and_progress() -> None:
    net, problem, w = setup("rg")
    logs: list[tuple[int, float, float]] = []
    final = train_offline(net, problem, w, small_cfg(), CPU, on_log=lambda *a: logs.append(a))
    steps = [s for s, _, _ in logs]
    assert steps == [0, 10, 20, 30, 40, 50, 60]
    lrs = {s: lr for s, _, lr in logs}
    assert lrs[20] == pytest.approx(1e-3) and lrs[30] == pytest.approx(5e-4)
    assert lrs[50] == pytest.approx(2.5e-4)
    assert logs[-1][1] == final < logs[0][1]


def test_mask_changes_training() -> None:
    finals = []
    for terminal in ("bootstrap", "mask"):
        net, problem, w = setup("td", terminal)
        finals.append(train_offline(net, problem, w, small_cfg(), CPU))
    assert finals[0] != finals[1]


def test_divergence_stops_the_run() -> None:
    net, problem, w = setup("td")
    with pytest.raises(DivergedError, match="loss is (nan|inf)"):
        train_offline(net, problem, w, small_cfg(lr=1e30, lr_decay=1.0, log_every=1), CPU)


def test_eval_hook_sees_the_training_net() -> None:
    net, problem, w = setup("td")
    seen: list[int] = []
    train_offline(
        net,
        problem,
        w,
        small_cfg(steps=20),
        CPU,
        on_eval=lambda s, n: seen.append(s),
        eval_every=5,
    )
    assert seen == [0, 5, 10, 15, 20]
    seen.clear()
    train_offline(net, problem, w, small_cfg(steps=3), CPU, on_eval=lambda s, n: seen.append(s))
    assert seen == [3]  # eval_every=0: the end only


def test_runaway_loss_counts_as_divergence() -> None:
    net, problem, w = setup("td")
    with pytest.raises(DivergedError, match="over 10 x max\\(the initial"):
        train_offline(
            net, problem, w, small_cfg(lr=1.0, lr_decay=1.0, log_every=1, max_loss_ratio=10), CPU
        )


def test_the_guard_scales_from_a_floor_for_runs_that_start_near_zero() -> None:
    """A continuation starting at RG's ~1e-9 may spike to TD's level without being stopped."""
    guard = DivergenceGuard(1e6, floor=1e-3)
    guard.check(1e-9, 0)
    guard.check(1e-2, 1)  # 1e7 x the first loss, but under 1e6 x the floor
    with pytest.raises(DivergedError, match="max\\(the initial 1e-09, 0.001\\)"):
        guard.check(2e3, 2)
    with pytest.raises(DivergedError, match="loss is nan"):
        DivergenceGuard(1e6, floor=1e-3).check(float("nan"), 0)
