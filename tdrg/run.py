"""One training run from a validated Config: env -> data -> trainer -> MLflow run."""

from __future__ import annotations

import json
import logging
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from tdrg import tracking
from tdrg.config import Config, ConfigError, flatten
from tdrg.data.offline import load_transitions
from tdrg.data.transitions import Transitions, distinct
from tdrg.envs.registry import make_env
from tdrg.figures.gridworld import save
from tdrg.gradients import method_weights
from tdrg.measurements import Evaluator, Final
from tdrg.qnet import build_qnet, fingerprint
from tdrg.trainers.offline import OfflineProblem, train_offline
from tdrg.trainers.online import make_buffer, train_online

log = logging.getLogger(__name__)


def setup_torch(cfg: Config) -> tuple[torch.device, torch.dtype]:
    """Threads, denormal flushing, device and dtype for this job."""
    torch.set_num_threads(cfg.threads)
    torch.set_flush_denormal(cfg.train.flush_denormal)  # global state: set it either way
    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but no CUDA device is available (use device=auto or cpu)")
    device, dtype = _device(cfg)
    if device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = cfg.train.tf32
        torch.backends.cudnn.allow_tf32 = cfg.train.tf32
    return device, dtype


def name_of(cfg: Config) -> str:
    """The MLflow run name of this config (docs/mlflow.md)."""
    phi = cfg.method.phi if cfg.method.name == "residual" else None
    return tracking.run_name(
        cfg.env.name, cfg.method.name, cfg.gamma, cfg.setting.name, cfg.seed, phi
    )


@dataclass
class _Member:
    """One job of a group: its config, MLflow run, network and measurements."""

    cfg: Config
    name: str
    tr: tracking.TrackedRun
    net: torch.nn.Module
    init_fp: str
    evaluator: Evaluator | None = None
    last: dict[str, float] = field(default_factory=dict)
    eval_seconds: float = 0.0
    train_seconds: float = 0.0

    def evaluate(self, step: int, model: torch.nn.Module) -> None:
        assert self.evaluator is not None
        t = time.perf_counter()
        self.last.update(self.evaluator.at(step, model))
        self.eval_seconds += time.perf_counter() - t
        self.tr.metrics(self.last, step)


def group_key(dcfg: Any, force: bool = False) -> str | None:
    """Jobs with equal keys can train as one ensemble (they differ in `seed` only); None: alone.

    Offline only, and only where stacking is faster (`ensemble_fits`) unless `force`.
    """
    from tdrg.config import to_config
    from tdrg.trainers.ensemble import ensemble_fits

    cfg = dcfg if isinstance(dcfg, Config) else to_config(dcfg)
    if cfg.setting.name != "offline":
        return None
    if not force and _device(cfg)[0].type == "cpu":
        env = make_env(cfg.env)
        u = _distinct_count(cfg, env)
        if not ensemble_fits(cfg.train, env.feature_dim, env.n_actions, u):
            return None
    flat = flatten(cfg)
    flat.pop("seed")
    return json.dumps(flat, sort_keys=True)


_U_CACHE: dict[tuple[str, str], int] = {}


def _distinct_count(cfg: Config, env: Any) -> int:
    """Distinct states of the config's dataset (memoised: the launcher asks once per job)."""
    key = (repr(cfg.env), repr(cfg.data))
    if key not in _U_CACHE:
        _U_CACHE[key] = len(distinct(load_transitions(cfg.env, cfg.data, env)).states)
    return _U_CACHE[key]


def run(cfg: Config, output_dir: str | None = None) -> dict[str, Any]:
    """Train one configured run into its own MLflow run; return its summary."""
    out = run_group([cfg], [output_dir])[0]
    if isinstance(out, BaseException):
        raise out
    return out


def run_group(
    cfgs: list[Config], output_dirs: list[str | None]
) -> list[dict[str, Any] | BaseException]:
    """Train jobs that differ only in seed together (one MLflow run each).

    One job trains alone (offline or online); several train as a stacked ensemble. A failure
    of the shared part fails every member; a member that diverges fails alone.
    """
    head = cfgs[0]
    device, dtype = setup_torch(head)
    try:
        env = make_env(head.env)
    except ValueError as e:
        raise ConfigError(f"env: {e}") from e
    client = tracking.open_store(head.tracking.uri)
    exp = tracking.experiment_id(client, head.tracking.experiment, head.tracking.artifact_root)
    members: list[_Member] = []
    outcomes: list[dict[str, Any] | BaseException | None] = [None] * len(cfgs)
    try:
        for cfg, out_dir in zip(cfgs, output_dirs, strict=True):
            members.append(_open(client, exp, cfg, out_dir, env, device, dtype))
        finals = _train(members, env, device, dtype)
    except BaseException as e:
        for m in members:
            m.tr.__exit__(type(e), e, e.__traceback__)
        if len(cfgs) == 1 or isinstance(e, KeyboardInterrupt):
            raise
        return [e] * len(cfgs)
    for i, (m, final) in enumerate(zip(members, finals, strict=True)):
        try:
            if isinstance(final, BaseException):
                raise final
            outcomes[i] = _finish(m, final, env)
        except Exception as e:
            m.tr.__exit__(type(e), e, e.__traceback__)
            outcomes[i] = e
        else:
            m.tr.__exit__(None, None, None)
    return outcomes  # type: ignore[return-value]


def _device(cfg: Config) -> tuple[torch.device, torch.dtype]:
    use_cuda = cfg.device == "cuda" or (cfg.device == "auto" and torch.cuda.is_available())
    return torch.device("cuda" if use_cuda else "cpu"), getattr(torch, cfg.train.dtype)


def _open(
    client: Any,
    exp: str,
    cfg: Config,
    output_dir: str | None,
    env: Any,
    device: torch.device,
    dtype: torch.dtype,
) -> _Member:
    """Create the job's MLflow run, log its config and build its network."""
    tags = {
        tracking.TAG_SWEEP: tracking.sweep_id(),
        tracking.TAG_COMMIT: tracking.git_commit(),
        tracking.TAG_OUTPUT_DIR: output_dir or "",
        "tdrg.env": cfg.env.name,
        "tdrg.method": cfg.method.name,
        "tdrg.setting": cfg.setting.name,
        "tdrg.scale": cfg.scale.name,
    }
    name = name_of(cfg)
    tr = tracking.TrackedRun(client, exp, name, tags)
    try:
        tr.log_params(flatten(cfg))
        tr.text(OmegaConf.to_yaml(OmegaConf.structured(cfg)), "config.yaml")
        net = build_qnet(env.feature_dim, cfg.train.hidden, env.n_actions, cfg.seed, dtype)
        net.to(device)
        init_fp = fingerprint(net)
        tr.log_params(
            {
                "init_fingerprint": init_fp,
                "model.n_params": sum(p.numel() for p in net.parameters()),
                "device.resolved": str(device),
            }
        )
    except BaseException as e:
        tr.__exit__(type(e), e, e.__traceback__)
        raise
    return _Member(cfg, name, tr, net, init_fp)


def _train(
    members: list[_Member], env: Any, device: torch.device, dtype: torch.dtype
) -> list[float | BaseException]:
    """Train every member (alone, online, or stacked); return each final loss or its error."""
    head = members[0].cfg
    weights = method_weights(head.method.name, head.method.phi)
    t0 = time.perf_counter()
    if head.setting.name == "online":
        (m,) = members
        buffer = make_buffer(env, head.setting, head.seed)
        m.evaluator = Evaluator(
            env, None, head.gamma, head.eval, head.seed, head.train.steps, device
        )
        m.evaluator.probe, m.evaluator.terminal = head.probe, head.method.terminal
        log.info("%s: online, init %s, on %s", m.name, m.init_fp, device)

        def evaluate_online(step: int, model: torch.nn.Module) -> None:
            m.evaluator.data = distinct(buffer.transitions())  # state sets over the replay
            m.evaluate(step, model)

        result = train_online(
            m.net,
            env,
            weights,
            head.gamma,
            head.method.terminal,
            head.train,
            head.setting,
            head.seed,
            device,
            on_log=lambda s, loss, lr: m.tr.metrics({"loss": loss, "lr": lr}, s),
            on_eval=evaluate_online,
            eval_every=head.eval.every,
            on_env=lambda s, stats: m.tr.metrics(stats, s),
            desc=m.name,
            buffer=buffer,
        )
        m.tr.log_params(_data_params(buffer.transitions(), len(m.evaluator.data.states)))
        finals: list[float | BaseException] = [result.final_loss]
    else:
        transitions = load_transitions(head.env, head.data, env)
        data = distinct(transitions)
        problem = OfflineProblem.build(
            data, env, head.gamma, head.method.terminal, device, dtype, head.train.distinct_states
        )
        for m in members:
            m.tr.log_params(_data_params(transitions, len(data.states)))
            m.evaluator = Evaluator(
                env, data, m.cfg.gamma, m.cfg.eval, m.cfg.seed, m.cfg.train.steps, device
            )
            m.evaluator.probe, m.evaluator.terminal = m.cfg.probe, m.cfg.method.terminal
        log.info(
            "%s: %d samples (%d distinct states), init %s, on %s%s",
            members[0].name,
            len(transitions),
            len(data.states),
            members[0].init_fp,
            device,
            f" (+{len(members) - 1} stacked members)" if len(members) > 1 else "",
        )
        t0 = time.perf_counter()
        if len(members) == 1:
            (m,) = members
            finals = [
                train_offline(
                    m.net,
                    problem,
                    weights,
                    head.train,
                    device,
                    on_log=lambda s, loss, lr: m.tr.metrics({"loss": loss, "lr": lr}, s),
                    on_eval=m.evaluate,
                    eval_every=head.eval.every,
                    desc=m.name,
                )
            ]
        else:
            from tdrg.trainers.ensemble import train_ensemble

            def on_eval(step: int, models: list[torch.nn.Module | None]) -> None:
                for mm, model in zip(members, models, strict=True):
                    if model is not None:
                        mm.evaluate(step, model)

            finals = list(
                train_ensemble(
                    [m.net for m in members],
                    problem,
                    weights,
                    head.train,
                    device,
                    on_log=lambda k, s, loss, lr: members[k].tr.metrics(
                        {"loss": loss, "lr": lr}, s
                    ),
                    on_eval=on_eval,
                    eval_every=head.eval.every,
                    desc=f"{members[0].name} +{len(members) - 1}",
                )
            )
    seconds = time.perf_counter() - t0
    for m in members:  # a shared loop: each member is charged the whole wall time
        m.train_seconds = seconds - m.eval_seconds - m.tr.seconds
    return finals


def _finish(m: _Member, final_loss: float, env: Any) -> dict[str, Any]:
    """End-of-run measurements, artifacts and summary metrics of one member."""
    assert m.evaluator is not None
    train_seconds = m.train_seconds
    t = time.perf_counter()
    fin = m.evaluator.final(m.net, m.last, final_loss)
    m.eval_seconds += time.perf_counter() - t
    steps = m.cfg.train.steps
    m.tr.metrics(fin.metrics, steps)
    for key, points in fin.series.items():
        for i, v in points:
            m.tr.metric(key, v, i)
    m.tr.set_tags(fin.tags)
    _log_outputs(m.tr, fin, m.net, env.feature_dim, m.cfg)
    summary = {
        "final_loss": final_loss,
        "final_reward": fin.metrics["final_reward"],
        "regime": fin.tags["tdrg.regime"],
        "train_seconds": train_seconds,
        "eval_seconds": m.eval_seconds,
        "tracking_seconds": m.tr.seconds,
    }
    m.tr.metrics(
        {k: summary[k] for k in ("train_seconds", "eval_seconds", "tracking_seconds")}, steps
    )
    log.info(
        "%s: final loss %.3g, reward %.3g, regime %s, %.1f s training (run %s)",
        m.name,
        final_loss,
        fin.metrics["final_reward"],
        summary["regime"],
        train_seconds,
        m.tr.run_id,
    )
    return {"run_id": m.tr.run_id, "name": m.name, "init_fingerprint": m.init_fp, **summary}


def _data_params(t: Transitions, n_distinct: int) -> dict[str, int]:
    """Dataset size params (online: the replay buffer's content at the end)."""
    return {
        "data.size": len(t),
        "data.distinct_states": n_distinct,
        "data.n_episodes": int(t.episodes.max()) + 1 if len(t) else 0,
    }


def _log_outputs(
    tr: tracking.TrackedRun, fin: Final, net: torch.nn.Module, in_dim: int, cfg: Config
) -> None:
    """Tables, figures, and the model: weights (state_dict) and what rebuilds it (`model/`)."""
    with tempfile.TemporaryDirectory() as d:
        for rel, df in fin.tables.items():
            path = Path(d) / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            df.to_parquet(path, index=False) if rel.endswith(".parquet") else df.to_csv(
                path, index=False
            )
            tr.artifact(path, str(Path(rel).parent))
        for rel, fig in fin.figures.items():
            path = save(fig, Path(d) / rel)
            tr.artifact(path, str(Path(rel).parent))
        torch.save({k: v.cpu() for k, v in net.state_dict().items()}, Path(d) / "state_dict.pt")
        spec = {
            "in_dim": in_dim,
            "hidden": list(cfg.train.hidden),
            "n_actions": int(net[-1].out_features),
            "dtype": cfg.train.dtype,
            "env": cfg.env.name,
            "encoding": cfg.env.encoding,
            "obs_scale": cfg.env.obs_scale,
            "builder": "tdrg.qnet.mlp",
        }
        (Path(d) / "model.json").write_text(json.dumps(spec, indent=2))
        tr.artifact(Path(d) / "state_dict.pt", "model")
        tr.artifact(Path(d) / "model.json", "model")
