"""Full-batch offline training: one forward pass over the dataset's distinct states per step."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from tdrg.config import TrainConfig
from tdrg.data.transitions import DistinctStates
from tdrg.envs.base import PaperEnv
from tdrg.gradients import MethodWeights, bellman_loss
from tdrg.trainers.few_rows import mlp_forward


class DivergedError(RuntimeError):
    """The loss became NaN or infinite: the run is stopped and marked failed."""


@dataclass(frozen=True)
class OfflineProblem:
    """A dataset as tensors on the training device, in distinct-state form."""

    x: torch.Tensor  # (U, feature_dim) network input of every distinct state
    s_idx: torch.Tensor  # (N,)
    actions: torch.Tensor  # (N,)
    next_idx: torch.Tensor  # (N,)
    rewards: torch.Tensor  # (N,)
    bootstrap_mask: torch.Tensor | None  # (N,) 0 at terminal s' when masking, else None
    gamma: float
    two_pass: bool = False
    """x holds the N states, then the N next states, and `loss` runs the net over each half."""

    @classmethod
    def build(
        cls,
        data: DistinctStates,
        env: PaperEnv,
        gamma: float,
        terminal: str,
        device: torch.device,
        dtype: torch.dtype,
        distinct_rows: bool = True,
    ) -> OfflineProblem:
        """Tensors for `data`; `distinct_rows=False` gives the plain two-pass layout instead
        (x = all N states then all N next states, one forward pass over each, the next states'
        under no_grad when the method has no bootstrap gradient), the benchmarks' baseline."""

        def t(a: np.ndarray, dt: torch.dtype) -> torch.Tensor:
            return torch.as_tensor(a, dtype=dt, device=device)

        if not distinct_rows:
            n = len(data.s_idx)
            data = DistinctStates(
                states=np.concatenate([data.states[data.s_idx], data.states[data.next_idx]]),
                s_idx=np.arange(n),
                next_idx=np.arange(n, 2 * n),
                actions=data.actions,
                rewards=data.rewards,
                terminated=data.terminated,
                truncated=data.truncated,
            )

        mask = None
        if terminal == "mask":
            mask = t(1.0 - data.terminated.astype(np.float64), dtype)
        return cls(
            x=t(env.features(data.states), dtype),
            s_idx=t(data.s_idx, torch.long),
            actions=t(data.actions, torch.long),
            next_idx=t(data.next_idx, torch.long),
            rewards=t(data.rewards, dtype),
            bootstrap_mask=mask,
            gamma=gamma,
            two_pass=not distinct_rows,
        )

    def loss(self, net: nn.Module, weights: MethodWeights) -> torch.Tensor:
        """The Bellman loss of `net` on the whole dataset, with the method's gradient.

        A stacked net (output (K, U, A)) gives one loss per member, shape (K,)."""
        if self.two_pass:
            n = len(self.actions)
            q_sa = net(self.x[:n])[..., self.s_idx, self.actions]
            with torch.set_grad_enabled(torch.is_grad_enabled() and weights.bootstrap != 0):
                q_next = net(self.x[n:])[..., self.next_idx - n, :]
        else:
            q = mlp_forward(net, self.x)  # (U, A), or (K, U, A) for K stacked members
            q_sa = q[..., self.s_idx, self.actions]
            q_next = q[..., self.next_idx, :]
        return bellman_loss(q_sa, q_next, self.rewards, self.gamma, weights, self.bootstrap_mask)


class DivergenceGuard:
    """Raise DivergedError on a NaN/inf loss or one `ratio` times above the first seen."""

    def __init__(self, ratio: float) -> None:
        self.ratio = ratio
        self.first: float | None = None

    def check(self, loss: float, step: int) -> None:
        if not math.isfinite(loss):
            raise DivergedError(f"loss is {loss} at step {step}")
        if self.first is None:
            self.first = loss
        elif self.ratio > 0 and loss > self.ratio * max(self.first, 1e-12):
            raise DivergedError(
                f"loss {loss:.3g} at step {step} is over {self.ratio:g} x "
                f"the initial {self.first:.3g}"
            )


LogFn = Callable[[int, float, float], None]  # (step, loss, lr)
EvalFn = Callable[[int, nn.Module], None]


def descend(loss: torch.Tensor, opt: torch.optim.Optimizer, sched: Any) -> None:
    """One optimiser step down `loss`, then one step of the learning-rate schedule."""
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()
    sched.step()


def make_optimizer(
    net: nn.Module, cfg: TrainConfig, device: torch.device
) -> tuple[torch.optim.Adam, torch.optim.lr_scheduler.StepLR]:
    """Adam with the paper's step decay (lr x decay every `lr_decay_every` steps)."""
    fused = cfg.fused_adam and (device.type in ("cpu", "cuda"))
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, fused=fused or None)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=cfg.lr_decay_every, gamma=cfg.lr_decay)
    return opt, sched


def train_offline(
    net: nn.Module,
    problem: OfflineProblem,
    weights: MethodWeights,
    cfg: TrainConfig,
    device: torch.device,
    on_log: LogFn | None = None,
    on_eval: EvalFn | None = None,
    eval_every: int = 0,
    desc: str = "train",
) -> float:
    """Run `cfg.steps` full-batch Adam steps; return the final loss (after the last step).

    `on_log(step, loss, lr)` is called every `cfg.log_every` steps with the loss at the
    parameters before that step's update; `on_eval(step, net)` every `eval_every` steps
    (if > 0) and after the last step.
    """
    opt, sched = make_optimizer(net, cfg, device)
    guard = DivergenceGuard(cfg.max_loss_ratio)
    bar = tqdm(total=cfg.steps, desc=desc, unit="step", disable=not cfg.progress, mininterval=1.0)
    try:
        for step in range(cfg.steps):
            loss = problem.loss(net, weights)
            if step % cfg.log_every == 0:
                value = loss.item()
                guard.check(value, step)
                lr = opt.param_groups[0]["lr"]
                if on_log is not None:
                    on_log(step, value, lr)
                bar.set_postfix(loss=f"{value:.3g}", lr=f"{lr:.2g}", refresh=False)
            if on_eval is not None and eval_every > 0 and step % eval_every == 0:
                on_eval(step, net)
            descend(loss, opt, sched)
            bar.update(1)
    finally:
        bar.close()
    with torch.no_grad():
        final = problem.loss(net, weights).item()
    guard.check(final, cfg.steps)
    if on_log is not None:
        on_log(cfg.steps, final, opt.param_groups[0]["lr"])
    if on_eval is not None:
        on_eval(cfg.steps, net)
    return final
