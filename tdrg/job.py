"""One Hydra job, top to bottom: env → data → nets → tracked runs → fit → measurements.

A job trains `trials` seeds (seed … seed+trials−1), each into its own MLflow run with the
names, params, metrics and artifacts it would have alone. Offline they train stacked in one
program; online one by one. A member that diverges fails alone; the job then raises.
"""

from __future__ import annotations

import logging
import time
from contextlib import ExitStack
from dataclasses import replace
from typing import Any

import torch

from tdrg import tracking
from tdrg.artifacts import log_outputs
from tdrg.config import Config, ConfigError, flatten
from tdrg.data.transitions import DistinctStates, Transitions, distinct
from tdrg.envs.base import PaperEnv
from tdrg.envs.registry import make_env
from tdrg.evaluator import Evaluator
from tdrg.gradients import method_weights
from tdrg.qnet import build_qnet, fingerprint
from tdrg.training.loop import DivergedError, fit
from tdrg.training.offline import OfflineLearner, OfflineProblem
from tdrg.training.online import OnlineLearner

log = logging.getLogger(__name__)


def run(cfg: Config, output_dir: str | None = None, progress: bool = True) -> list[dict[str, Any]]:
    """Train every trial of the job; return one summary per MLflow run (raise if one failed)."""
    device, dtype = setup_torch(cfg)
    env = make_env(cfg.env)
    trials = [replace(cfg, seed=cfg.seed + k, trials=1) for k in range(cfg.trials)]
    offline = cfg.setting.name == "offline"
    transitions = env.dataset(cfg.data) if offline else None
    store = tracking.open_experiment(cfg.tracking)
    groups = [trials] if offline else [[t] for t in trials]  # online trials: one by one
    results: list[dict[str, Any] | BaseException] = []
    for group in groups:
        results += _run_group(group, env, transitions, store, device, dtype, output_dir, progress)
    failures = [r for r in results if isinstance(r, BaseException)]
    if failures:
        raise failures[0]
    return results  # type: ignore[return-value]


def _run_group(
    members: list[Config],
    env: PaperEnv,
    transitions: Transitions | None,
    store: tracking.Experiment,
    device: torch.device,
    dtype: torch.dtype,
    output_dir: str | None,
    progress: bool,
) -> list[dict[str, Any] | BaseException]:
    """Train members that share everything but the seed as one learner, one run each."""
    head, k = members[0], len(members)
    weights = method_weights(head.method.name, head.method.phi)
    nets = [
        build_qnet(env.feature_dim, head.train.hidden, env.n_actions, m.seed, dtype)
        for m in members
    ]
    nets = [net.to(device) for net in nets]
    inits = [fingerprint(net) for net in nets]
    with ExitStack() as stack:
        runs = [
            stack.enter_context(store.start_run(name_of(m), _tags(m, output_dir, i, k)))
            for i, m in enumerate(members)
        ]
        for tr, m, net, init in zip(runs, members, nets, inits, strict=True):
            tr.log_params({**flatten(m), **_net_params(net, init, device)})
            tr.text(tracking.config_yaml(m), "config.yaml")
        if transitions is not None:
            data = distinct(transitions)
            problem = OfflineProblem.build(
                data, env, head.gamma, head.method.terminal, device, dtype,
                "distinct" if head.train.distinct_states else head.train.plain_layout,
                head.train.few_rows,
            )  # fmt: skip
            learner: Any = OfflineLearner(nets, problem, weights, head.train, device)
            eval_data = lambda: data  # noqa: E731
            for tr in runs:
                tr.log_params(_data_params(transitions, len(data.states)))
        else:
            learner = OnlineLearner(
                nets[0], env, weights, head.gamma, head.method.terminal, head.train,
                head.setting, head.seed, device,
            )  # fmt: skip
            stack.callback(learner.close)
            eval_data = learner.eval_data
        evaluators = [
            Evaluator(env, m, device, fixed_data=transitions is not None) for m in members
        ]
        hooks = TrackingHooks(runs, evaluators, eval_data)
        log.info(
            "%s%s: init %s, on %s",
            name_of(head),
            f" (+{k - 1} stacked trials)" if k > 1 else "",
            inits[0],
            device,
        )
        t0 = time.perf_counter()
        finals = fit(learner, head.train, hooks, head.eval.every, name_of(head), progress)
        if transitions is not None:
            learner.finish([i for i, f in enumerate(finals) if not isinstance(f, BaseException)])
        else:
            for tr in runs:
                tr.log_params(_data_params(learner.buffer.transitions(), len(eval_data().states)))
        wall = time.perf_counter() - t0
        shared = wall - sum(hooks.eval_seconds) - sum(tr.seconds for tr in runs)
        out: list[dict[str, Any] | BaseException] = []
        for i, (tr, m, net, final) in enumerate(zip(runs, members, nets, finals, strict=True)):
            try:
                if isinstance(final, DivergedError):
                    raise final
                summary = _finish(tr, m, net, evaluators[i], eval_data(), final, env,
                                  shared / k, hooks.eval_seconds[i])  # fmt: skip
                out.append({**summary, "init_fingerprint": inits[i]})
            except Exception as e:
                tr.fail(e)
                out.append(e)
    return out


class TrackingHooks:
    """The loop's hooks for a job: log each member's metrics into its run, evaluate it."""

    def __init__(
        self,
        runs: list[tracking.TrackedRun],
        evaluators: list[Evaluator],
        data: Any,
    ) -> None:
        self.runs, self.evaluators, self.data = runs, evaluators, data
        self.eval_seconds = [0.0] * len(runs)

    def on_log(self, step: int, logs: list[dict[str, float] | None]) -> None:
        for tr, values in zip(self.runs, logs, strict=True):
            if values is not None:
                tr.metrics(values, step)

    def on_eval(self, step: int, models: list[torch.nn.Module | None]) -> None:
        data: DistinctStates = self.data()
        for i, (tr, ev, net) in enumerate(zip(self.runs, self.evaluators, models, strict=True)):
            if net is not None:
                t = time.perf_counter()
                values = ev.at(step, net, data)
                self.eval_seconds[i] += time.perf_counter() - t
                tr.metrics(values, step)


def _finish(
    tr: tracking.TrackedRun,
    cfg: Config,
    net: torch.nn.Module,
    ev: Evaluator,
    data: DistinctStates,
    final_loss: float,
    env: PaperEnv,
    train_seconds: float,
    eval_seconds: float,
) -> dict[str, Any]:
    """End-of-run measurements, artifacts and summary metrics of one run."""
    t = time.perf_counter()
    fin = ev.final(net, data, final_loss)
    eval_seconds += time.perf_counter() - t
    steps = cfg.train.steps
    tr.metrics(fin.metrics, steps)
    for key, points in fin.series.items():
        for i, v in points:
            tr.metric(key, v, i)
    tr.set_tags(fin.tags)
    log_outputs(tr, fin, net, env.feature_dim, cfg)
    summary = {
        "final_loss": final_loss,
        "final_reward": fin.metrics["final_reward"],
        "regime": fin.tags["tdrg.regime"],
        "train_seconds": train_seconds,
        "eval_seconds": eval_seconds,
        "tracking_seconds": tr.seconds,
    }
    tr.metrics(
        {k: summary[k] for k in ("train_seconds", "eval_seconds", "tracking_seconds")}, steps
    )
    log.info(
        "%s: final loss %.3g, reward %.3g, regime %s, %.1f s training (run %s)",
        name_of(cfg), final_loss, fin.metrics["final_reward"], summary["regime"],
        train_seconds, tr.run_id,
    )  # fmt: skip
    return {"run_id": tr.run_id, "name": name_of(cfg), **summary}


def setup_torch(cfg: Config) -> tuple[torch.device, torch.dtype]:
    """Threads, denormal flushing, device and dtype for this job."""
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(cfg.train.flush_denormal)  # global state: set it either way
    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but no CUDA device is available (use device=auto or cpu)")
    use_cuda = cfg.device == "cuda" or (cfg.device == "auto" and torch.cuda.is_available())
    device = torch.device("cuda" if use_cuda else "cpu")
    if device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = cfg.train.tf32
        torch.backends.cudnn.allow_tf32 = cfg.train.tf32
    return device, getattr(torch, cfg.train.dtype)


def name_of(cfg: Config) -> str:
    """The MLflow run name of this config (docs/mlflow.md)."""
    phi = cfg.method.phi if cfg.method.name == "residual" else None
    return tracking.run_name(
        cfg.env.name, cfg.method.name, cfg.gamma, cfg.setting.name, cfg.seed, phi
    )


def _tags(cfg: Config, output_dir: str | None, i: int, k: int) -> dict[str, str]:
    tags = {
        tracking.TAG_SWEEP: tracking.sweep_id(),
        tracking.TAG_COMMIT: tracking.git_commit(),
        tracking.TAG_OUTPUT_DIR: output_dir or "",
        "tdrg.env": cfg.env.name,
        "tdrg.method": cfg.method.name,
        "tdrg.setting": cfg.setting.name,
        "tdrg.scale": cfg.scale.name,
    }
    if k > 1:
        tags[tracking.TAG_STACK] = f"{i + 1}/{k}"
    return tags


def _net_params(net: torch.nn.Module, init: str, device: torch.device) -> dict[str, Any]:
    return {
        "init_fingerprint": init,
        "model.n_params": sum(p.numel() for p in net.parameters()),
        "device.resolved": str(device),
    }


def _data_params(t: Transitions, n_distinct: int) -> dict[str, int]:
    """Dataset size params (online: the replay buffer's content at the end)."""
    return {
        "data.size": len(t),
        "data.distinct_states": n_distinct,
        "data.n_episodes": int(t.episodes.max()) + 1 if len(t) else 0,
    }
