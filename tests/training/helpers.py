"""Drive the training API (tdrg.training.api) as the tests need: callbacks in, final losses (or
the raised error) out."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from tdrg.config import (
    Config,
    EnvConfig,
    EvalConfig,
    MethodConfig,
    ModelConfig,
    SettingConfig,
    TrainConfig,
    validate,
)
from tdrg.data.baird_dataset import baird_dataset
from tdrg.data.replay import ReplayBuffer
from tdrg.envs.baird import Baird
from tdrg.envs.base import PaperEnv
from tdrg.evaluation.weights import weight_norm
from tdrg.training import api
from tdrg.training.gradients import MethodWeights
from tdrg.training.loop import DivergedError
from tdrg.training.offline import OfflineLearner, OfflineProblem
from tdrg.training.online import OnlineLearner

ENV_KEYS = ("env_steps", "episodes", "episode_return", "buffer_fill")


class CallbackHooks:
    """Hooks that forward to plain callbacks: per member `on_log(k, step, loss, lr)` when
    stacked, else `on_log(step, loss, lr)`; `on_eval(step, models or the one model)`."""

    def __init__(
        self,
        on_log: Callable[..., Any] | None = None,
        on_eval: Callable[..., Any] | None = None,
        on_env: Callable[..., Any] | None = None,
        stacked: bool = False,
    ) -> None:
        self._log, self._eval, self._env, self.stacked = on_log, on_eval, on_env, stacked

    def on_log(self, step: int, logs: list[dict[str, float] | None]) -> None:
        for k, v in enumerate(logs):
            if v is None:
                continue
            if self._log is not None:
                args = (step, v["loss"], v["lr"])
                self._log(k, *args) if self.stacked else self._log(*args)
            if self._env is not None:
                self._env(step, {key: v[key] for key in ENV_KEYS})

    def on_eval(self, step: int, models: list[nn.Module | None]) -> None:
        if self._eval is not None:
            self._eval(step, models if self.stacked else models[0])


def train_offline(
    net: nn.Module,
    problem: OfflineProblem,
    weights: MethodWeights,
    cfg: TrainConfig,
    device: torch.device,
    on_log: Callable[..., Any] | None = None,
    on_eval: Callable[..., Any] | None = None,
    eval_every: int = 0,
) -> float:
    """One net, full batch: its final loss; DivergedError is raised."""
    learner = OfflineLearner([net], problem, weights, cfg, device)
    (final,) = api.train(learner, cfg, CallbackHooks(on_log, on_eval), eval_every).finals
    if isinstance(final, DivergedError):
        raise final
    return final


def train_ensemble(
    nets: list[nn.Module],
    problem: OfflineProblem,
    weights: MethodWeights,
    cfg: TrainConfig,
    device: torch.device,
    on_log: Callable[..., Any] | None = None,
    on_eval: Callable[..., Any] | None = None,
    eval_every: int = 0,
) -> list[float | DivergedError]:
    """K stacked nets: each final loss or its error; trained parameters copied back."""
    learner = OfflineLearner(nets, problem, weights, cfg, device)
    hooks = CallbackHooks(on_log, on_eval, stacked=True)
    return api.train(learner, cfg, hooks, eval_every).finals


@dataclass
class OnlineResult:
    final_loss: float
    env_steps: int
    episodes: int
    episode_returns: list[float]
    buffer: ReplayBuffer


def train_online(
    net: nn.Module,
    env: PaperEnv,
    weights: MethodWeights,
    gamma: float,
    terminal: str,
    train: TrainConfig,
    setting: SettingConfig,
    seed: int,
    device: torch.device,
    **callbacks: Any,
) -> OnlineResult:
    """One online run: the final full-buffer loss and behaviour counts; errors raised.
    `callbacks`: on_log, on_eval, on_env (CallbackHooks) and eval_every."""
    learner = OnlineLearner(net, env, weights, gamma, terminal, train, setting, seed, device)
    eval_every = callbacks.pop("eval_every", 0)
    try:
        hooks = CallbackHooks(**callbacks)
        (final,) = api.train(learner, train, hooks, eval_every).finals
    finally:
        learner.close()
    if isinstance(final, DivergedError):
        raise final
    a = learner.actor
    return OnlineResult(final, a.steps, a.episodes, list(a.returns), learner.buffer)


def baird_cfg(
    method: str, steps: int = 600, trials: int = 1, dtype: str = "float32", **method_kw
) -> Config:
    return validate(
        Config(
            env=EnvConfig(name="baird", gamma=0.99, encoding="features"),
            method=MethodConfig(name=method, **method_kw),
            model=ModelConfig(name="linear"),
            train=TrainConfig(
                steps=steps,
                lr=0.1,
                lr_decay=1.0,
                lr_decay_every=100,
                optimizer="sgd",
                log_every=50,
                progress=False,
                max_loss_ratio=0,
                dtype=dtype,
            ),
            eval=EvalConfig(every=0),
            gamma=0.99,
            trials=trials,
        )
    )


def trained(cfg: Config) -> tuple[list[torch.nn.Module], list[float], list[float]]:
    """The trained nets of `cfg` on the star, their initial weight norms, their final losses."""
    got: list = []

    def keep(learner) -> None:
        got.extend(learner.nets)
        got.append([weight_norm(n) for n in learner.nets])

    h = api.train_config(cfg, Baird(), transitions=baird_dataset(), on_learner=keep)
    *nets, before = got
    return nets, before, h.finals  # the learner copies trained members back into its nets
