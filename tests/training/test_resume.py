"""A learner stopped at a checkpoint and resumed in a fresh process state ends bitwise where
an uninterrupted one does: offline, stacked and online (replay, RNGs, the env mid-episode)."""

from __future__ import annotations

import io
from typing import Any

import pytest
import torch

from tdrg.config import SettingConfig, TrainConfig
from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.transitions import distinct
from tdrg.envs.classic import CartPole
from tdrg.envs.gridworld import GridWorld
from tdrg.training.gradients import method_weights
from tdrg.training.loop import fit
from tdrg.training.offline import OfflineLearner, OfflineProblem
from tdrg.training.online import OnlineLearner
from tdrg.training.qnet import build_qnet
from tests.training.helpers import CallbackHooks

CPU = torch.device("cpu")


class Stop(Exception):
    """Stands for the kill: raised right after the checkpoint is written."""


class StopAt:
    """Checkpoints: save (through real torch serialisation, weights_only) at `step`, then stop."""

    def __init__(self, learner: Any, step: int) -> None:
        self.learner, self.step = learner, step
        self.saved: dict[str, Any] | None = None

    def due(self, step: int) -> bool:
        return step == self.step

    def save(self, step: int, loop: dict[str, Any]) -> None:
        buf = io.BytesIO()
        torch.save({"loop": loop, "learner": self.learner.state_dict()}, buf)
        buf.seek(0)
        self.saved = torch.load(buf, weights_only=True)
        raise Stop


def cfg(steps: int = 120) -> TrainConfig:
    return TrainConfig(
        steps=steps, lr=1e-3, lr_decay=0.5, lr_decay_every=50, log_every=10, progress=False
    )


def logged(losses: list) -> CallbackHooks:
    return CallbackHooks(on_log=lambda *a: losses.append(a), stacked=True)


def offline_learner(k: int, method: str = "td") -> OfflineLearner:
    env = GridWorld()
    data = distinct(grid_dataset(env))
    problem = OfflineProblem.build(data, env, 0.95, "bootstrap", CPU, torch.float32)
    nets = [
        build_qnet(env.feature_dim, [16, 16], env.n_actions, s, torch.float32) for s in range(k)
    ]
    return OfflineLearner(nets, problem, method_weights(method), cfg(), CPU)


def params(model: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in model.parameters()]


@pytest.mark.parametrize("k", [1, 3])
def test_offline_resume_is_bitwise(k: int) -> None:
    torch.set_num_threads(1)
    ref_logs: list = []
    ref = offline_learner(k)
    ref_final = fit(ref, cfg(), logged(ref_logs), progress=False)

    first_logs: list = []
    a = offline_learner(k)
    stop = StopAt(a, 70)
    with pytest.raises(Stop):
        fit(a, cfg(), logged(first_logs), progress=False, checkpoints=stop)
    assert stop.saved is not None and stop.saved["loop"]["step"] == 70
    b = offline_learner(k)  # a fresh process: the same init, then the checkpoint
    b.load_state_dict(stop.saved["learner"])
    rest_logs: list = []
    final = fit(b, cfg(), logged(rest_logs), progress=False, resume=stop.saved["loop"])

    assert final == ref_final
    assert first_logs + rest_logs == ref_logs  # no step logged twice, none missing
    for p, q in zip(params(ref.model), params(b.model), strict=True):
        assert torch.equal(p, q)


@pytest.mark.parametrize(
    ("env", "max_steps", "at"),
    [(GridWorld(), 30, 50), (CartPole(), 0, 70)],
    ids=["gridworld", "cartpole"],
)
def test_online_resume_is_bitwise_mid_episode(env: Any, max_steps: int, at: int) -> None:
    torch.set_num_threads(1)
    setting = SettingConfig(
        name="online", batch_size=16, buffer_size=300, warmup=40, max_episode_steps=max_steps
    )

    def learner() -> OnlineLearner:
        net = build_qnet(env.feature_dim, [16, 16], env.n_actions, 1, torch.float32)
        return OnlineLearner(
            net, env, method_weights("td"), 0.9, "bootstrap", cfg(), setting, 3, CPU
        )

    ref = learner()
    ref_logs: list = []
    ref_final = fit(ref, cfg(), logged(ref_logs), progress=False)
    a = learner()
    stop = StopAt(a, at)
    with pytest.raises(Stop):
        fit(a, cfg(), logged([]), progress=False, checkpoints=stop)
    assert stop.saved is not None
    assert stop.saved["learner"]["actor"]["actions"], "the checkpoint should fall mid-episode"
    b = learner()
    b.load_state_dict(stop.saved["learner"])
    rest_logs: list = []
    final = fit(b, cfg(), logged(rest_logs), progress=False, resume=stop.saved["loop"])
    assert final == ref_final
    assert rest_logs == [x for x in ref_logs if x[1] >= at]
    assert b.actor.returns == ref.actor.returns and b.actor.steps == ref.actor.steps
    assert (b.buffer.transitions().states == ref.buffer.transitions().states).all()
    for p, q in zip(params(ref.net), params(b.net), strict=True):
        assert torch.equal(p, q)
