"""Train without tracking: a learner from a config, the one loop, its history back. No MLflow.

    env = GridWorld(); data = distinct(grid_dataset(env))
    history = train_config(cfg, env, data=data, transitions=...)   # offline; trials=K stacks
    history.finals, history.logs[k]                                 # per member

The tracked job (tdrg/run/job.py), the tests and benchmarks/ build their learners here and
drive them through `train`, so what they time or check is the product's step (lr schedule
included).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import torch
from torch import nn

from tdrg.config import Config
from tdrg.data.transitions import DistinctStates, Transitions, distinct
from tdrg.envs.base import PaperEnv
from tdrg.training.emphatic import row_emphasis
from tdrg.training.gradients import GRADIENT_TD, method_weights
from tdrg.training.linear import build_linear_q
from tdrg.training.loop import Checkpoints, DivergedError, Hooks, Stop, fit
from tdrg.training.offline import OfflineLearner, OfflineProblem
from tdrg.training.online import OnlineLearner
from tdrg.training.qnet import build_qnet

CPU = torch.device("cpu")
Learner = OfflineLearner | OnlineLearner


@dataclass
class History:
    """What a training gave back: each member's logged points and its final loss (or error)."""

    finals: list[float | DivergedError]
    logs: list[list[tuple[int, dict[str, float]]]] = field(default_factory=list)
    """Per member: (step, {loss, lr, extras}) at every log step it was live."""


class Recorder:
    """Hooks that keep the history and forward to other hooks (if any)."""

    def __init__(self, k: int, then: Hooks | None = None) -> None:
        self.logs: list[list[tuple[int, dict[str, float]]]] = [[] for _ in range(k)]
        self.then = then

    def on_log(self, step: int, logs: list[dict[str, float] | None]) -> None:
        for member, values in zip(self.logs, logs, strict=True):
            if values is not None:
                member.append((step, dict(values)))
        if self.then is not None:
            self.then.on_log(step, logs)

    def on_eval(self, step: int, models: list[nn.Module | None]) -> None:
        if self.then is not None:
            self.then.on_eval(step, models)


def stacks(cfg: Config) -> bool:
    """Whether a config's trials train as one stacked learner (offline) or one by one."""
    return cfg.setting.name == "offline"


def build_nets(
    cfg: Config, env: PaperEnv, seeds: list[int], dtype: torch.dtype = torch.float32
) -> list[nn.Module]:
    """One freshly initialised Q-network per seed (`train.hidden` wide, or `model=linear`), on
    the CPU."""
    if cfg.model.name == "linear":
        init = cfg.model.init
        return [build_linear_q(env.feature_dim, env.n_actions, s, dtype, init) for s in seeds]
    t = cfg.train
    return [build_qnet(env.feature_dim, t.hidden, env.n_actions, s, dtype, t.init) for s in seeds]


def make_learner(
    cfg: Config,
    env: PaperEnv,
    nets: list[nn.Module],
    device: torch.device = CPU,
    dtype: torch.dtype = torch.float32,
    transitions: Transitions | None = None,
    data: DistinctStates | None = None,
) -> Learner:
    """The learner of `cfg` for `nets`: online (one net), or offline over `transitions` (its
    distinct-state form `data` is built if not given), stacked when there are several nets."""
    weights = method_weights(cfg.method.name, cfg.method.phi)
    if not stacks(cfg):
        (net,) = nets
        return OnlineLearner(
            net,
            env,
            weights,
            cfg.gamma,
            cfg.method.terminal,
            cfg.train,
            cfg.setting,
            cfg.seed,
            device,
        )
    if data is None:
        assert transitions is not None, "an offline learner needs its transitions"
        data = distinct(transitions)
    layout = "distinct" if cfg.train.distinct_states else cfg.train.plain_layout
    problem = OfflineProblem.build(data, env, cfg.gamma, cfg.method.terminal, device, dtype, layout)
    if cfg.method.name == "rg_ds":
        pairs = np.stack([data.s_idx, data.actions], axis=1)
        _, groups = np.unique(pairs, axis=0, return_inverse=True)
        index = torch.as_tensor(groups.reshape(-1), dtype=torch.long, device=device)
        problem = replace(problem, groups=index, n_groups=int(groups.max()) + 1)
    if cfg.method.name in GRADIENT_TD:
        problem = replace(problem, gradient_td=cfg.method.name, beta_ratio=cfg.method.beta_ratio)
    if cfg.method.name == "etd":
        problem = replace(problem, emphasis=_emphasis(cfg, env, data, problem, device, dtype))
    return OfflineLearner(
        nets, problem, weights, cfg.train, device, data, transitions, cfg.method.target_period
    )


def _emphasis(
    cfg: Config,
    env: PaperEnv,
    data: DistinctStates,
    problem: OfflineProblem,
    device: torch.device,
    dtype: torch.dtype,
) -> torch.Tensor:
    """method=etd: each row's emphasis under the env's target policy (tdrg.training.emphatic)."""
    actions = np.asarray(env.target_policy(data.states), dtype=np.int64)  # type: ignore[attr-defined]
    mask = None if problem.bootstrap_mask is None else problem.bootstrap_mask.cpu().numpy()
    m = row_emphasis(data, actions, cfg.gamma, mask)
    return torch.as_tensor(m, dtype=dtype, device=device)


def train(
    learner: Any,
    cfg: Any,
    hooks: Hooks | None = None,
    eval_every: int = 0,
    *,
    desc: str = "train",
    progress: bool = False,
    checkpoints: Checkpoints | None = None,
    resume: dict[str, Any] | None = None,
    stop: Stop | None = None,
) -> History:
    """Run `fit` on `learner` for `cfg.steps` (a TrainConfig) and copy the live stacked
    members back into their nets; the history of every member, no tracking involved."""
    recorder = Recorder(learner.k, hooks)
    finals = fit(learner, cfg, recorder, eval_every, desc, progress, checkpoints, resume, stop)
    learner.finish([k for k, f in enumerate(finals) if not isinstance(f, BaseException)])
    return History(finals, recorder.logs)


def train_config(
    cfg: Config,
    env: PaperEnv,
    transitions: Transitions | None = None,
    hooks: Hooks | None = None,
    on_learner: Callable[[Learner], None] | None = None,
) -> History:
    """Train `cfg.trials` seeds of `cfg` on `env` (offline on `transitions`) on the CPU, in
    float32, evaluating through `hooks` every `eval.every` steps."""
    seeds = [cfg.seed + k for k in range(cfg.trials)]
    groups = [seeds] if stacks(cfg) else [[s] for s in seeds]
    out = History([], [])
    for group in groups:
        member = replace(cfg, seed=group[0])
        learner = make_learner(member, env, build_nets(cfg, env, group), transitions=transitions)
        if on_learner is not None:
            on_learner(learner)
        try:
            h = train(learner, cfg.train, hooks, cfg.eval.every)
        finally:
            learner.close()
        out.finals += h.finals
        out.logs += h.logs
    return out
