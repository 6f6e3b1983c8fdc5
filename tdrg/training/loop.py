"""The one training loop: offline, stacked and online training differ only in the learner.

A `Learner` holds K members (K = 1 is the ordinary run; K > 1 stacked trials) and knows how to
compute their losses and take a step; `fit` owns everything else once: the schedule of logging
and evaluation, the divergence check, the progress bar and the final loss.
"""

from __future__ import annotations

import contextlib
import math
from typing import Any, Protocol

import torch
from torch import nn
from tqdm.auto import tqdm

from tdrg.config import TrainConfig


class DivergedError(RuntimeError):
    """The loss became NaN, infinite or too large: the run is stopped and marked failed."""


class DivergenceGuard:
    """Raise DivergedError on a NaN/inf loss or one `ratio` times above max(first, floor)."""

    def __init__(self, ratio: float, floor: float = 1e-12) -> None:
        self.ratio, self.floor = ratio, max(floor, 1e-12)
        self.first: float | None = None

    def check(self, loss: float, step: int) -> None:
        if not math.isfinite(loss):
            raise DivergedError(f"loss is {loss} at step {step}")
        if self.first is None:
            self.first = loss
        elif self.ratio > 0 and loss > self.ratio * max(self.first, self.floor):
            raise DivergedError(
                f"loss {loss:.3g} at step {step} is over {self.ratio:g} x "
                f"max(the initial {self.first:.3g}, {self.floor:g})"
            )


class Learner(Protocol):
    """K members trained together: what `fit` needs to drive them."""

    k: int

    def losses(self, step: int) -> torch.Tensor:
        """(K,) losses at the current parameters, with their graph (online: acts first)."""
        ...

    def update(self, total: torch.Tensor) -> None:
        """One optimiser and schedule step down `total` (the sum over live members)."""
        ...

    def lr(self) -> float: ...

    def models(self) -> list[nn.Module]:
        """Each member's network as it is now (for evaluation; may be copies)."""
        ...

    def drop(self, k: int) -> None:
        """Member k diverged: keep its parameters as they are now and stop moving it."""
        ...

    def final_losses(self) -> list[float]:
        """Each member's loss after the last step (offline: the dataset; online: the buffer)."""
        ...

    def extras(self) -> dict[str, float]:
        """Metrics to log beside the loss at each log step (online: behaviour statistics)."""
        ...


class Checkpoints(Protocol):
    """Where the loop's checkpoints go: `due` is asked at log steps, `save` at a step boundary
    (before that step's losses) with the loop's own state beside the learner's."""

    def due(self, step: int) -> bool: ...

    def save(self, step: int, loop: dict[str, Any]) -> None: ...


class Stop(Protocol):
    """How a stop request (a signal, tdrg/run/signals.py) reaches the loop: while `deferred()`
    a request only sets a flag; the loop writes a checkpoint at the next step boundary when
    `requested()`, then `check()` raises."""

    def deferred(self) -> contextlib.AbstractContextManager[None]: ...

    def requested(self) -> int | None: ...

    def check(self) -> None: ...


class Hooks(Protocol):
    """What a run does with the loop's progress; lists hold one entry per member."""

    def on_log(self, step: int, logs: list[dict[str, float] | None]) -> None:
        """Loss, lr and extras of each live member (None once it diverged)."""
        ...

    def on_eval(self, step: int, models: list[nn.Module | None]) -> None:
        """Evaluate each live member's network (None once it diverged)."""
        ...


def make_optimizer(
    params: Any, cfg: TrainConfig, device: torch.device
) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.StepLR]:
    """Adam (or `train.optimizer=sgd`) with the paper's step decay (lr x decay every
    `lr_decay_every` steps)."""
    fused = cfg.fused_adam and (device.type in ("cpu", "cuda"))
    opt: Any
    if cfg.optimizer == "sgd":  # the textbook expected update: plain gradient steps
        opt = torch.optim.SGD(params, lr=cfg.lr)
    else:
        opt = torch.optim.Adam(params, lr=cfg.lr, fused=fused or None)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=cfg.lr_decay_every, gamma=cfg.lr_decay)
    return opt, sched


def descend(loss: torch.Tensor, opt: torch.optim.Optimizer, sched: Any) -> None:
    """One optimiser step down `loss`, then one step of the learning-rate schedule."""
    opt.zero_grad(set_to_none=True)
    loss.backward()
    opt.step()
    sched.step()


class _Members:
    """The K members' standing in the loop: divergence guards, who is live, results so far."""

    def __init__(self, learner: Learner, cfg: TrainConfig, hooks: Hooks) -> None:
        self.learner, self.hooks, self.k = learner, hooks, learner.k
        self.guards = [DivergenceGuard(cfg.max_loss_ratio, cfg.loss_floor) for _ in range(self.k)]
        self.results: list[float | DivergedError | None] = [None] * self.k
        self.live = list(range(self.k))
        self.live_idx: torch.Tensor | None = None

    def restore(self, resume: dict[str, Any]) -> int:
        """Take a checkpoint's loop state; the step to go on from."""
        for g, first in zip(self.guards, resume["guards"], strict=True):
            g.first = first
        for k, message in resume["errors"].items():
            self.results[int(k)] = DivergedError(message)
        self.live = [int(k) for k in resume["live"]]
        self.live_idx = None if len(self.live) == self.k else torch.tensor(self.live)
        return int(resume["step"])

    def state(self, step: int) -> dict[str, Any]:
        return {
            "step": step,
            "guards": [g.first for g in self.guards],
            "live": list(self.live),
            "errors": {
                k: str(r) for k, r in enumerate(self.results) if isinstance(r, DivergedError)
            },
        }

    def check_and_log(self, step: int, values: list[float]) -> None:
        """Check each live member's loss; drop the diverged, log the rest."""
        logs: list[dict[str, float] | None] = [None] * self.k
        extras = self.learner.extras()
        for k in list(self.live):
            try:
                self.guards[k].check(values[k], step)
            except DivergedError as err:
                self.results[k] = err
                self.learner.drop(k)
                self.live.remove(k)
                self.live_idx = torch.tensor(self.live, dtype=torch.long)
                continue
            logs[k] = {"loss": values[k], "lr": self.learner.lr(), **extras}
        if any(log is not None for log in logs):
            self.hooks.on_log(step, logs)

    def models(self) -> list[nn.Module | None]:
        nets = self.learner.models()
        return [nets[k] if k in self.live else None for k in range(self.k)]

    def total(self, losses: torch.Tensor) -> torch.Tensor:
        """The sum of the live members' losses (what one step descends)."""
        if self.live_idx is None:
            return losses.sum()
        return losses[self.live_idx.to(losses.device)].sum()


def fit(
    learner: Learner,
    cfg: TrainConfig,
    hooks: Hooks,
    eval_every: int = 0,
    desc: str = "train",
    progress: bool = True,
    checkpoints: Checkpoints | None = None,
    resume: dict[str, Any] | None = None,
    stop: Stop | None = None,
) -> list[float | DivergedError]:
    """Train for `cfg.steps`; return each member's final loss, or the error that stopped it.

    Every `cfg.log_every` steps: each member's loss (at the parameters before that step's
    update) is checked for divergence and logged; every `eval_every` steps (if > 0) the
    members are evaluated. After the last step: the final losses, checked and logged, and a
    last evaluation. A member that diverges stops alone; the others go on.

    With `checkpoints`, a checkpoint is written at log steps where it is due, and with `stop`
    (the run layer passes tdrg.run.signals) at the next step boundary after SIGTERM/SIGINT,
    after which `stop.check()` raises. `resume` is the loop state of a checkpoint whose
    learner state the caller has already loaded.
    """
    members = _Members(learner, cfg, hooks)
    first_step = members.restore(resume) if resume is not None else 0
    bar = tqdm(
        total=cfg.steps,
        initial=first_step,
        desc=desc,
        unit="step",
        disable=not progress,
        mininterval=1.0,
    )
    deferring = checkpoints is not None and stop is not None
    signal_guard = stop.deferred() if deferring else contextlib.nullcontext()  # type: ignore[union-attr]
    try:
        with signal_guard:
            for step in range(first_step, cfg.steps):
                if checkpoints is not None and step > first_step:
                    asked = stop is not None and stop.requested() is not None
                    if asked or (step % cfg.log_every == 0 and checkpoints.due(step)):
                        checkpoints.save(step, members.state(step))
                if stop is not None:
                    stop.check()
                if not _step(learner, cfg, hooks, members, step, eval_every, bar):
                    break
    finally:
        bar.close()
    if members.live:
        finals = learner.final_losses()
        for k in members.live:
            members.results[k] = finals[k]
        members.check_and_log(cfg.steps, finals)
        hooks.on_eval(cfg.steps, members.models())
    assert all(r is not None for r in members.results)
    return members.results  # type: ignore[return-value]


def _step(
    learner: Learner,
    cfg: TrainConfig,
    hooks: Hooks,
    members: _Members,
    step: int,
    eval_every: int,
    bar: Any,
) -> bool:
    """One step: losses (logged and checked at log steps), evaluation when due, the update.
    False when no member is left to train."""
    losses = learner.losses(step)
    if step % cfg.log_every == 0:
        values = losses.tolist()
        lr = learner.lr()
        members.check_and_log(step, values)
        shown = [values[k] for k in members.live]
        best = f"{min(shown):.3g}" if shown else "nan"
        bar.set_postfix(loss=best, lr=f"{lr:.2g}", refresh=False)
    if not members.live:
        return False
    if eval_every > 0 and step % eval_every == 0:
        hooks.on_eval(step, members.models())
    learner.update(members.total(losses))
    bar.update(1)
    return True
