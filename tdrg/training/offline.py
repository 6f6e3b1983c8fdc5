"""Full-batch offline training: one forward pass over the dataset's distinct states per step."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from tdrg.config import TrainConfig
from tdrg.data.transitions import DistinctStates, Transitions
from tdrg.envs.base import PaperEnv
from tdrg.training.gradients import (
    MethodWeights,
    bellman_loss,
    double_sample_loss,
    emphatic_loss,
    gradient_td_loss,
    target_bellman_loss,
)
from tdrg.training.linear import stack_members
from tdrg.training.loop import descend, make_optimizer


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
    next_target: torch.Tensor | None = None
    """(N,) the env's target-policy action at each s' (Baird: solid): the bootstrap is
    Q(s', that action) instead of max Q(s', .). None: the max (every paper env)."""
    groups: torch.Tensor | None = None
    """(N,) which (s, a) each row samples: set, the loss is double-sampling RG (method=rg_ds)
    over the rows of each (s, a)."""
    n_groups: int = 0
    emphasis: torch.Tensor | None = None
    """(N,) each row's emphasis (method=etd, tdrg.training.emphatic), else None."""
    gradient_td: str | None = None
    """tdc | gtd2: the loss takes the secondary head's values (`aux`); None: not gradient-TD."""
    beta_ratio: float = 0.0
    """The secondary weights' step over the primary's (the book's β/α), for gradient_td."""

    @classmethod
    def build(
        cls,
        data: DistinctStates,
        env: PaperEnv,
        gamma: float,
        terminal: str,
        device: torch.device,
        dtype: torch.dtype,
        layout: str = "distinct",
    ) -> OfflineProblem:
        """Tensors for `data` in one of three row layouts:

        - distinct: one forward pass over the U distinct states (the default, fastest);
        - two_pass: x = all N states then all N next states, one forward pass over each, the
          next states' under no_grad when the method has no bootstrap gradient (the paper's code);
        - joined: the same 2N rows in one forward pass (fewer, larger matmuls).
        """
        if layout not in ("distinct", "two_pass", "joined"):
            raise ValueError(f"unknown row layout {layout!r} (distinct | two_pass | joined)")

        def t(a: np.ndarray, dt: torch.dtype) -> torch.Tensor:
            return torch.as_tensor(a, dtype=dt, device=device)

        if layout != "distinct":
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
        policy = getattr(env, "target_policy", None)
        next_target = None if policy is None else t(policy(data.states[data.next_idx]), torch.long)
        return cls(
            x=t(env.features(data.states), dtype),
            s_idx=t(data.s_idx, torch.long),
            actions=t(data.actions, torch.long),
            next_idx=t(data.next_idx, torch.long),
            rewards=t(data.rewards, dtype),
            bootstrap_mask=mask,
            gamma=gamma,
            two_pass=layout == "two_pass",
            next_target=next_target,
        )

    def _q(self, net: nn.Module, grad_next: bool) -> tuple[torch.Tensor, torch.Tensor]:
        """Q(s_i, a_i) (..., N) and Q(s'_i, .) (..., N, A), or (..., N, 1) under a target policy."""
        if self.two_pass:
            n = len(self.actions)
            q_sa = net(self.x[:n])[..., self.s_idx, self.actions]
            with torch.set_grad_enabled(torch.is_grad_enabled() and grad_next):
                q_next = net(self.x[n:])[..., self.next_idx - n, :]
        else:
            q = net(self.x)  # (U, A), or (K, U, A) for K stacked members
            q_sa = q[..., self.s_idx, self.actions]
            q_next = q[..., self.next_idx, :]
        return q_sa, self._target_action(q_next)

    def loss(
        self,
        net: nn.Module,
        weights: MethodWeights,
        target: nn.Module | None = None,
        aux: nn.Module | None = None,
    ) -> torch.Tensor:
        """The Bellman loss of `net` on the whole dataset, with the method's gradient; with a
        `target` net, the target-network gradient (its value is still `net`'s residual);
        `aux`: gradient-TD's secondary head (same shape as `net`).

        A stacked net (output (K, U, A)) gives one loss per member, shape (K,)."""
        if self.gradient_td is not None:
            assert aux is not None, "gradient-TD needs its secondary head"
            q_sa, q_next = self._q(net, True)
            u_sa = aux(self.x)[..., self.s_idx, self.actions]
            return gradient_td_loss(
                q_sa,
                q_next,
                u_sa,
                self.rewards,
                self.gamma,
                self.gradient_td,
                self.beta_ratio,
                self.bootstrap_mask,
            )
        if self.emphasis is not None:
            q_sa, q_next = self._q(net, True)
            return emphatic_loss(
                q_sa, q_next, self.rewards, self.gamma, self.emphasis, self.bootstrap_mask
            )
        if self.groups is not None:
            q_sa, q_next = self._q(net, True)
            return double_sample_loss(
                q_sa,
                q_next,
                self.rewards,
                self.gamma,
                self.groups,
                self.n_groups,
                self.bootstrap_mask,
            )
        q_sa, q_next = self._q(net, weights.bootstrap != 0)
        if target is None:
            return bellman_loss(
                q_sa, q_next, self.rewards, self.gamma, weights, self.bootstrap_mask
            )
        with torch.no_grad():
            t_sa, t_next = self._q(target, False)
        return target_bellman_loss(
            q_sa, q_next, t_sa, t_next, self.rewards, self.gamma, weights, self.bootstrap_mask
        )

    def _target_action(self, q_next: torch.Tensor) -> torch.Tensor:
        if self.next_target is None:
            return q_next
        return q_next.gather(-1, self.next_target.expand(q_next.shape[:-1]).unsqueeze(-1))


class OfflineLearner:
    """K members on one full-batch problem: one net (K = 1) or K stacked nets in one program.

    K = 1 trains the network itself; K > 1 stacks the
    members' weights (tdrg.training.stacked) so each step is one batched program. One Adam
    over the (stacked) parameters is K independent Adams: it is elementwise. `data` and
    `transitions` are the dataset it trains on (what evaluation and tracking read).
    """

    fixed_data = True
    """The states measured are the dataset's, the same at every evaluation."""

    def __init__(
        self,
        nets: list[nn.Module],
        problem: OfflineProblem,
        weights: MethodWeights,
        cfg: TrainConfig,
        device: torch.device,
        data: DistinctStates | None = None,
        transitions: Transitions | None = None,
        target_period: int = 0,
    ) -> None:
        self.nets, self.problem, self.weights = nets, problem, weights
        self._data, self._transitions = data, transitions
        self.k = len(nets)
        self.model: nn.Module = nets[0] if self.k == 1 else stack_members(nets)
        self.target_period = target_period
        self.target: nn.Module | None = None
        """A copy of the model refreshed every `target_period` steps (None: no target net)."""
        if target_period > 0:
            self.target = copy.deepcopy(self.model).requires_grad_(False)
        self.aux: nn.Module | None = None
        """Gradient-TD's secondary weights: a copy of the model started at 0 (the book's w₀)."""
        params = list(self.model.parameters())
        if problem.gradient_td is not None:
            self.aux = copy.deepcopy(self.model)
            with torch.no_grad():
                for p in self.aux.parameters():
                    p.zero_()
            params += list(self.aux.parameters())
        self.opt, self.sched = make_optimizer(params, cfg, device)
        self._to_freeze: list[int] = []  # frozen after this step's update: its graph needs them

    def losses(self, step: int) -> torch.Tensor:
        if self.target is not None and step >= 0 and step % self.target_period == 0:
            self.target.load_state_dict(self.model.state_dict())
        return self.problem.loss(self.model, self.weights, self.target, self.aux).reshape(self.k)

    def update(self, total: torch.Tensor) -> None:
        descend(total, self.opt, self.sched)
        for k in self._to_freeze:
            self.model.freeze_member(k, self.opt)  # type: ignore[operator]
            if self.aux is not None:
                self.aux.freeze_member(k, self.opt)  # type: ignore[operator]
        self._to_freeze.clear()

    def lr(self) -> float:
        return float(self.opt.param_groups[0]["lr"])

    def models(self) -> list[nn.Module]:
        if self.k == 1:
            return [self.model]
        return [self.model.member(k) for k in range(self.k)]  # type: ignore[operator]

    def drop(self, k: int) -> None:
        if self.k > 1:
            self.model.copy_member_to(k, self.nets[k])  # type: ignore[operator]
            self._to_freeze.append(k)

    def final_losses(self) -> list[float]:
        with torch.no_grad():
            return self.losses(-1).tolist()

    def extras(self) -> dict[str, float]:
        return {}

    def state_dict(self) -> dict[str, Any]:
        """The (stacked) parameters, Adam's moments and the schedule: all a step depends on."""
        state = {
            "model": self.model.state_dict(),
            "opt": self.opt.state_dict(),
            "sched": self.sched.state_dict(),
        }
        if self.target is not None:
            state["target"] = self.target.state_dict()
        if self.aux is not None:
            state["aux"] = self.aux.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.model.load_state_dict(state["model"])
        self.opt.load_state_dict(state["opt"])
        self.sched.load_state_dict(state["sched"])
        if self.target is not None:
            self.target.load_state_dict(state["target"])
        if self.aux is not None:
            self.aux.load_state_dict(state["aux"])

    def eval_data(self) -> DistinctStates:
        """The dataset in distinct-state form: what state values and sets are over."""
        assert self._data is not None, "OfflineLearner(data=...) was not given"
        return self._data

    def transitions(self) -> Transitions:
        """The dataset's transitions (its size and digest are logged)."""
        assert self._transitions is not None, "OfflineLearner(transitions=...) was not given"
        return self._transitions

    def close(self) -> None:
        """Nothing to release (online learners close their env)."""

    def finish(self, live: list[int]) -> None:
        """Copy the live stacked members' trained parameters back into their networks."""
        if self.k > 1:
            for k in live:
                self.model.copy_member_to(k, self.nets[k])  # type: ignore[operator]
