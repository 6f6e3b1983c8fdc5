"""One training run from a validated Config: env -> data -> trainer -> MLflow run."""

from __future__ import annotations

import json
import logging
import tempfile
import time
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
    if cfg.train.flush_denormal:
        torch.set_flush_denormal(True)
    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but no CUDA device is available (use device=auto or cpu)")
    use_cuda = cfg.device == "cuda" or (cfg.device == "auto" and torch.cuda.is_available())
    device = torch.device("cuda" if use_cuda else "cpu")
    return device, getattr(torch, cfg.train.dtype)


def name_of(cfg: Config) -> str:
    """The MLflow run name of this config (docs/mlflow.md)."""
    phi = cfg.method.phi if cfg.method.name == "residual" else None
    return tracking.run_name(
        cfg.env.name, cfg.method.name, cfg.gamma, cfg.setting.name, cfg.seed, phi
    )


def run(cfg: Config, output_dir: str | None = None) -> dict[str, Any]:
    """Train one configured run into its own MLflow run; return its summary."""
    device, dtype = setup_torch(cfg)
    try:
        env = make_env(cfg.env)
    except ValueError as e:
        raise ConfigError(f"env: {e}") from e
    client = tracking.open_store(cfg.tracking.uri)
    exp = tracking.experiment_id(client, cfg.tracking.experiment, cfg.tracking.artifact_root)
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
    with tracking.TrackedRun(client, exp, name, tags) as tr:
        tr.log_params(flatten(cfg))
        tr.text(OmegaConf.to_yaml(OmegaConf.structured(cfg)), "config.yaml")

        net = build_qnet(env.feature_dim, cfg.train.hidden, env.n_actions, cfg.seed, dtype)
        net.to(device)
        init_fp = fingerprint(net)
        n_params = sum(p.numel() for p in net.parameters())
        tr.log_params(
            {
                "init_fingerprint": init_fp,
                "model.n_params": n_params,
                "device.resolved": str(device),
            }
        )
        weights = method_weights(cfg.method.name, cfg.method.phi)
        last: dict[str, float] = {}
        eval_seconds = 0.0

        def on_log(step: int, loss: float, lr: float) -> None:
            tr.metrics({"loss": loss, "lr": lr}, step)

        def evaluate(step: int, model: torch.nn.Module) -> None:
            nonlocal eval_seconds
            t = time.perf_counter()
            last.update(evaluator.at(step, model))
            eval_seconds += time.perf_counter() - t
            tr.metrics(last, step)

        t0 = time.perf_counter()
        if cfg.setting.name == "offline":
            transitions = load_transitions(cfg.env, cfg.data, env)
            data = distinct(transitions)
            tr.log_params(_data_params(transitions, len(data.states)))
            log.info(
                "%s: %d samples (%d distinct states), %d params, init %s, on %s",
                name,
                len(transitions),
                len(data.states),
                n_params,
                init_fp,
                device,
            )
            problem = OfflineProblem.build(data, env, cfg.gamma, cfg.method.terminal, device, dtype)
            evaluator = Evaluator(env, data, cfg.gamma, cfg.eval, cfg.seed, cfg.train.steps, device)
            t0 = time.perf_counter()
            final_loss = train_offline(
                net,
                problem,
                weights,
                cfg.train,
                device,
                on_log=on_log,
                on_eval=evaluate,
                eval_every=cfg.eval.every,
                desc=name,
            )
        else:
            buffer = make_buffer(env, cfg.setting, cfg.seed)
            evaluator = Evaluator(env, None, cfg.gamma, cfg.eval, cfg.seed, cfg.train.steps, device)
            log.info("%s: online, %d params, init %s, on %s", name, n_params, init_fp, device)

            def evaluate_online(step: int, model: torch.nn.Module) -> None:
                evaluator.data = distinct(buffer.transitions())  # state sets over the replay
                evaluate(step, model)

            def on_env(step: int, stats: dict[str, float]) -> None:
                tr.metrics(stats, step)

            result = train_online(
                net,
                env,
                weights,
                cfg.gamma,
                cfg.method.terminal,
                cfg.train,
                cfg.setting,
                cfg.seed,
                device,
                on_log=on_log,
                on_eval=evaluate_online,
                eval_every=cfg.eval.every,
                on_env=on_env,
                desc=name,
                buffer=buffer,
            )
            final_loss = result.final_loss
            tr.log_params(_data_params(buffer.transitions(), len(evaluator.data.states)))
        train_seconds = time.perf_counter() - t0 - eval_seconds - tr.seconds
        t = time.perf_counter()
        fin = evaluator.final(net, last, final_loss)
        eval_seconds += time.perf_counter() - t
        tr.metrics(fin.metrics, cfg.train.steps)
        for key, points in fin.series.items():
            for i, v in points:
                tr.metric(key, v, i)
        tr.set_tags(fin.tags)
        _log_outputs(tr, fin, net, env.feature_dim, cfg)
        summary = {
            "final_loss": final_loss,
            "final_reward": fin.metrics["final_reward"],
            "regime": fin.tags["tdrg.regime"],
            "train_seconds": train_seconds,
            "eval_seconds": eval_seconds,
            "tracking_seconds": tr.seconds,
        }
        tr.metrics(
            {k: summary[k] for k in ("train_seconds", "eval_seconds", "tracking_seconds")},
            cfg.train.steps,
        )
        log.info(
            "%s: final loss %.3g, reward %.3g, regime %s, %.1f s training (run %s)",
            name,
            final_loss,
            fin.metrics["final_reward"],
            summary["regime"],
            summary["train_seconds"],
            tr.run_id,
        )
        return {"run_id": tr.run_id, "name": name, "init_fingerprint": init_fp, **summary}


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
