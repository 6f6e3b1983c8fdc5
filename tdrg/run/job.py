"""One Hydra job, top to bottom: env → data → nets → tracked runs → fit → measurements.

A job trains `trials` seeds (seed … seed+trials−1), each into its own MLflow run with the
names, params, metrics and artifacts it would have alone. Offline they train stacked in one
program; online one by one. A member that diverges fails alone; the job then raises.
"""

from __future__ import annotations

import functools
import logging
import time
from contextlib import ExitStack
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import torch

from tdrg import identity, tracking
from tdrg.config import Config, InitConfig, ThenConfig, flatten
from tdrg.data.cache import content_digest
from tdrg.data.transitions import DistinctStates, Transitions, distinct
from tdrg.envs.base import PaperEnv
from tdrg.evaluation.evaluator import Evaluator
from tdrg.run import bounds, checkpoint, compute, registry, signals, torch_setup
from tdrg.run.failures import CheckpointError, JobFailed
from tdrg.run.warm_start import Parent, load_parent, start_from
from tdrg.tracking import lease, replay, spool
from tdrg.tracking.artifacts import log_outputs
from tdrg.tracking.names import (
    M_LOSS,
    TAG_CODE_VERSION,
    TAG_COMPUTE,
    TAG_CONFIG_HASH,
    TAG_LEASE,
    TAG_REGIME,
    TAG_SEED_BASE,
    TAG_STAGE,
    TAG_STUDY,
    legacy_metric,
)
from tdrg.tracking.params import applicable
from tdrg.tracking.store_setup import store_fault
from tdrg.training import api
from tdrg.training.loop import DivergedError
from tdrg.training.qnet import fingerprint

log = logging.getLogger(__name__)

SETUP_NOTE = 50
"""A stack of this many trials or more says so before its set-up (networks, runs)."""


def run(cfg: Config, output_dir: str | None = None, progress: bool = True) -> list[dict[str, Any]]:
    """Train every trial of the job; return one summary per MLflow run (raise if one failed).

    If the tracking server went away, the runs' data is in spools: raise `spool.Unsent`."""
    with spool.raise_if_unsent():
        return _run(cfg, output_dir, progress)


def _run(cfg: Config, output_dir: str | None, progress: bool) -> list[dict[str, Any]]:
    device, dtype = torch_setup.setup_torch(cfg)
    env = registry.make_env(cfg.env)
    bounds.check_fits(cfg, env.feature_dim, env.n_actions, device, dtype)
    data = registry.dataset(env, cfg.data) if api.stacks(cfg) else None
    store = tracking.open_experiment(cfg.tracking)
    job = _Job(env, data, store, device, dtype, output_dir, progress)
    try:
        return _stages(job, cfg)
    except Exception as e:
        raise JobFailed(e, job.opened, {r: tracking.runs.ending(r) for r in job.opened}) from e


def _stages(job: _Job, cfg: Config) -> list[dict[str, Any]]:
    """The job's trials, then (`then.method`) each finished one's second stage."""
    parent = load_parent(cfg.init.from_run, job.store.client) if cfg.init.from_run else None
    trials = [replace(cfg, seed=cfg.seed + k, trials=1) for k in range(cfg.trials)]
    results = job.train(trials, [parent] * len(trials))
    if cfg.then.method:  # the second stage starts from each finished run's final model
        done = [(t, r) for t, r in zip(trials, results, strict=True) if isinstance(r, dict)]
        nexts = [_continuation(t, r["run_id"]) for t, r in done]
        parents = [load_parent(r["run_id"], job.store.client) for _, r in done]
        results += job.train(nexts, parents)
    failures = [r for r in results if isinstance(r, BaseException)]
    if failures:
        raise failures[0]
    return results  # type: ignore[return-value]


def _continuation(cfg: Config, parent_run: str) -> Config:
    """The second stage of `cfg`: its `then.method` from the run `parent_run`'s final model."""
    return replace(
        cfg,
        method=replace(cfg.method, name=cfg.then.method),
        init=InitConfig(from_run=parent_run),
        then=ThenConfig(),
        train=replace(cfg.train, steps=cfg.then.steps or cfg.train.steps),
    )


@dataclass
class _Job:
    """What every run of a job shares: the env, its dataset, the store, the device."""

    env: PaperEnv
    transitions: Transitions | None
    """The offline dataset (None online: each run fills its own replay)."""
    store: tracking.Experiment
    device: torch.device
    dtype: torch.dtype
    output_dir: str | None
    progress: bool
    _distinct: DistinctStates | None = None
    opened: list[str] = field(default_factory=list)
    """Ids of the MLflow runs this job opened (what a failure message can point to)."""

    def distinct_states(self) -> DistinctStates | None:
        """The offline dataset in distinct-state form, built once for every stage of the job."""
        if self._distinct is None and self.transitions is not None:
            self._distinct = distinct(self.transitions)
        return self._distinct

    def train(
        self, members: list[Config], parents: list[Parent | None]
    ) -> list[dict[str, Any] | BaseException]:
        """Offline: all members as one stacked group; online: one by one."""
        if not members or api.stacks(members[0]):
            return _run_group(self, members, parents) if members else []
        out: list[dict[str, Any] | BaseException] = []
        for m, p in zip(members, parents, strict=True):
            out += _run_group(self, [m], [p])
        return out


@dataclass
class _Group:
    """Members that share everything but the seed, found again in the store by their keys."""

    members: list[Config]
    parents: list[Parent | None]
    names: list[str]
    keys: list[str]
    reopen: list[str | None]
    """Per member: the run to reopen (resume), or None for a new run."""
    path: Any
    """Where the group's checkpoint lives."""
    epochs: list[int] = field(default_factory=list)
    """Per member: the epoch of the lease this process holds on its run key."""

    @property
    def head(self) -> Config:
        return self.members[0]

    @property
    def k(self) -> int:
        return len(self.members)


def _run_group(
    job: _Job, members: list[Config], parents: list[Parent | None]
) -> list[dict[str, Any] | BaseException]:
    """Train members that share everything but the seed as one learner, one run each.

    Each run is found again by its key: rerun with `resume=true`, a group whose runs all
    FINISHED is kept as it is, and one with KILLED runs goes on from its checkpoint in the
    same runs.
    """
    if len(members) >= SETUP_NOTE:  # a large stack sets up for a while before its first step
        log.info("%s: setting up %d stacked trials", name_of(members[0]), len(members))
    group, kept = _find_group(job, members, parents)
    if kept is not None:
        return kept
    resumes = group.head.resume and all(group.reopen)
    state = checkpoint.load_for(group.path, group.keys) if resumes else None
    _take_in_spools(job, group, state)
    _refuse_a_hole(job, group, state)
    nets, inits = _nets(job, group)
    with ExitStack() as stack:
        runs = _open_runs(job, group, stack)
        _log_start(runs, group, nets, inits, job.device)
        learner = api.make_learner(
            group.head, job.env, nets, job.device, job.dtype, job.transitions, job.distinct_states()
        )
        stack.callback(learner.close)
        if learner.fixed_data:
            _log_data(runs, group.head, learner, skip_resumed=True)
        evaluators = [
            Evaluator(job.env, m, job.device, learner.fixed_data, registry.measurements(job.env, m))
            for m in members
        ]
        hooks = TrackingHooks(runs, evaluators, learner.eval_data)
        resumed_at = _restore(state, learner, evaluators, hooks, runs)
        log.info(
            "%s%s: init %s, on %s%s",
            group.names[0],
            f" (+{group.k - 1} stacked trials)" if group.k > 1 else "",
            inits[0],
            job.device,
            f", resumed at step {resumed_at}" if any(group.reopen) else "",
        )
        clock = _Clock(state, hooks, runs)
        saver = _Checkpoints(group, learner, evaluators, hooks, runs, clock)
        history = api.train(
            learner,
            group.head.train,
            hooks,
            group.head.eval.every,
            desc=group.names[0],
            progress=job.progress,
            checkpoints=saver,
            resume=state["loop"] if state is not None else None,
            stop=signals,
        )
        if not learner.fixed_data:
            _log_data(runs, group.head, learner, skip_resumed=False)
        ended = _Ended(job.env, learner.eval_data(), clock.seconds() / group.k)
        out = _finish_all(runs, group, nets, inits, evaluators, hooks, history.finals, ended)
    if not any(isinstance(r, BaseException) and store_fault(r) for r in out):
        checkpoint.remove(group.path)  # every run of the group has ended with its status
    return out  # a store fault left its runs KILLED: the checkpoint is what they resume from


def _find_group(
    job: _Job, members: list[Config], parents: list[Parent | None]
) -> tuple[_Group, list[dict[str, Any] | BaseException] | None]:
    """The group's names, keys and runs to reopen; and its summaries if all runs FINISHED
    earlier and `resume` keeps them."""
    head, k = members[0], len(members)
    names = [name_of(m, p) for m, p in zip(members, parents, strict=True)]
    keys = [
        identity.run_key(
            flatten(m), identity.code_version(), f"{i + 1}/{k}", m.experiment.name, stage_of(p)
        )
        for i, (m, p) in enumerate(zip(members, parents, strict=True))
    ]
    found = [job.store.find(key) for key in keys]
    path = checkpoint.group_path(head.checkpoint.dir, keys)
    if head.resume and all(f is not None and f.info.status == "FINISHED" for f in found):
        log.info(
            "%s: already FINISHED in run %s; kept (resume=false trains anew)",
            names[0],
            found[0].info.run_id,
        )
        return _Group(members, parents, names, keys, [None] * k, path), [
            _stored_summary(f) for f in found
        ]
    client = job.store.client
    epochs = [
        lease.claim(
            client, job.store.experiment_id, key, functools.partial(job.store.find, key), name
        )
        for key, name in zip(keys, names, strict=True)
    ]  # RunBusy if a live process trains one of them; a gone one's run is KILLED now
    found = [job.store.find(key) for key in keys]
    # killed while its members were being finished: reopen the FINISHED ones too (their points
    # are kept, not logged twice) so that the group trains on without new runs beside them
    ended = head.resume and all(
        f is not None and f.info.status in ("KILLED", "FINISHED") for f in found
    )
    reopen = [
        f.info.run_id
        if head.resume and f is not None and (f.info.status == "KILLED" or ended)
        else None
        for f in found
    ]
    return _Group(members, parents, names, keys, reopen, path, epochs), None


def _take_in_spools(job: _Job, group: _Group, state: dict[str, Any] | None) -> None:
    """Before a run resumes, the points it spooled while its server was gone (the checkpoint
    names the spools) go into the store, so that the resumed run skips them as its own."""
    spools = state.get("spools") if state is not None else None
    for run_id, root in zip(group.reopen, spools or [], strict=False):
        if run_id and root:
            done = replay.take_in(Path(root), job.store.client, run_id)
            if done is not None:
                log.info(
                    "run %s: took in its spool %s (%d metric points, %d already there)",
                    run_id,
                    root,
                    done.metrics,
                    done.metrics_present,
                )


def _refuse_a_hole(job: _Job, group: _Group, state: dict[str, Any] | None) -> None:
    """A run whose checkpoint lies past the last point the store holds, while the spool that
    held the steps between is gone, would resume into a run with a hole: CheckpointError (one
    line; the run stays KILLED). A spool replayed before it was removed leaves no gap."""
    spools = state.get("spools") if state is not None else None
    if not spools:
        return
    step, every = int(state["loop"]["step"]), max(int(group.head.train.log_every), 1)
    for run_id, root, name in zip(group.reopen, spools, group.names, strict=False):
        if not run_id or not root or (Path(root) / spool.EVENTS).is_file():
            continue
        points = job.store.client.get_metric_history(run_id, M_LOSS)
        last = max((p.step for p in points), default=-1)
        if last < step - every:
            raise CheckpointError(
                f"{name} (run {run_id}): the store holds {M_LOSS} up to step {last} and its "
                f"checkpoint is at step {step}, but the spool {root} that held the steps "
                "between is gone; replay it if it was moved (python -m tdrg.tracking replay "
                "FOLDER), or train the run anew with resume=false"
            )


def _nets(job: _Job, group: _Group) -> tuple[list[torch.nn.Module], list[str]]:
    """The members' networks (from their parents' models if any) on the device, and their
    init fingerprints."""
    nets = api.build_nets(group.head, job.env, [m.seed for m in group.members], job.dtype)
    for net, parent in zip(nets, group.parents, strict=True):
        if parent is not None:
            start_from(net, parent)
    nets = [net.to(job.device) for net in nets]
    return nets, [fingerprint(net) for net in nets]


def _open_runs(job: _Job, group: _Group, stack: ExitStack) -> list[tracking.TrackedRun]:
    """Start (or reopen) one run per member; each ends with a status when `stack` closes."""
    runs = []
    kind = compute.compute_kind(job.device)
    for i, m in enumerate(group.members):
        tags = {
            **_tags(m, group.parents[i], job.output_dir, i, group.k),
            tracking.TAG_RUN_KEY: group.keys[i],
            TAG_LEASE: str(group.epochs[i]),
            TAG_COMPUTE: kind,
        }
        run = job.store.start_run(group.names[i], tags, group.reopen[i])
        runs.append(stack.enter_context(run))
        before = run.run.data.tags.get(TAG_COMPUTE) if run.resumed and run.run else None
        if compute.changed(before, kind):
            log.warning(
                "%s: trained so far on %s, resumes on %s: its numbers are no longer bitwise "
                "those of one uninterrupted run",
                group.names[i],
                before.split(" → ")[-1],
                kind,
            )
            run.set_tags({TAG_COMPUTE: f"{before} → {kind}"})
    job.opened += [tr.run_id for tr in runs]
    return runs


def _log_start(
    runs: list[tracking.TrackedRun],
    group: _Group,
    nets: list[torch.nn.Module],
    inits: list[str],
    device: torch.device,
) -> None:
    """Each run's params (config, net, parent) and its config.yaml."""
    for tr, m, net, init, parent in zip(
        runs, group.members, nets, inits, group.parents, strict=True
    ):
        tr.log_params({**applicable(flatten(m)), **_net_params(net, init, device)})
        if parent is not None:
            tr.log_params({"init.parent_fingerprint": parent.fingerprint})
        tr.text(tracking.config_yaml(m), "config.yaml")


def _log_data(
    runs: list[tracking.TrackedRun], cfg: Config, learner: Any, skip_resumed: bool
) -> None:
    """The data params and dataset input of each run: offline before training (a resumed run
    has them already), online at the end (the replay's content)."""
    t = learner.transitions()
    params = _data_params(t, len(learner.eval_data().states))
    for tr in runs:
        tr.log_params(params)
        if not (skip_resumed and tr.resumed):
            _log_dataset(tr, cfg, t)


def _restore(
    state: dict[str, Any] | None,
    learner: Any,
    evaluators: list[Evaluator],
    hooks: TrackingHooks,
    runs: list[tracking.TrackedRun],
) -> int:
    """Load a checkpoint's learner and evaluators; tag reopened runs; the step resumed at."""
    if state is not None:
        learner.load_state_dict(state["learner"])
        for ev, st in zip(evaluators, state["evaluators"], strict=True):
            ev.load_state_dict(st)
        hooks.eval_seconds = list(state["eval_seconds"])
    resumed_at = int(state["loop"]["step"]) if state is not None else 0
    for tr in runs:
        if tr.resumed:
            tr.set_tags({tracking.TAG_RESUMED: resumed_at})
    return resumed_at


@dataclass(frozen=True)
class _Ended:
    """What every member's end shares: the env, the states measured, its training seconds."""

    env: PaperEnv
    data: DistinctStates
    train_seconds: float


@dataclass(frozen=True)
class _Member:
    """One member at its end: what `_finish` measures, logs and sums up."""

    cfg: Config
    name: str
    net: torch.nn.Module
    evaluator: Evaluator
    final_loss: float
    eval_seconds: float
    ended: _Ended


def _finish_all(
    runs: list[tracking.TrackedRun],
    group: _Group,
    nets: list[torch.nn.Module],
    inits: list[str],
    evaluators: list[Evaluator],
    hooks: TrackingHooks,
    finals: list[float | DivergedError],
    ended: _Ended,
) -> list[dict[str, Any] | BaseException]:
    """End each member's run in turn: its summary, or the error it failed with."""
    out: list[dict[str, Any] | BaseException] = []
    for i, (tr, final) in enumerate(zip(runs, finals, strict=True)):
        for other in runs[i:]:  # members still waiting their turn are alive too
            other.heartbeat()
        try:
            if isinstance(final, DivergedError):
                raise final
            member = _Member(
                group.members[i],
                group.names[i],
                nets[i],
                evaluators[i],
                final,
                hooks.eval_seconds[i],
                ended,
            )
            out.append({**_finish(tr, member), "init_fingerprint": inits[i]})
        except Exception as e:
            tr.fail(e)
            out.append(e)
    return out


class _Clock:
    """The group's training seconds: this process's wall time since training (re)started, less
    its evaluation and tracking time, plus what a resumed checkpoint had counted before (its
    restored `eval_seconds` hold the earlier segments' evaluation, so subtracting all of them
    from this segment's wall time made `time/train_seconds` negative after a resume)."""

    def __init__(
        self, state: dict | None, hooks: TrackingHooks, runs: list[tracking.TrackedRun]
    ) -> None:
        self.hooks, self.runs = hooks, runs
        self.before = float((state or {}).get("train_seconds", 0.0))
        self.t0 = time.perf_counter()
        self.eval0 = sum(hooks.eval_seconds)
        self.track0 = sum(tr.seconds for tr in runs)

    def seconds(self) -> float:
        wall = time.perf_counter() - self.t0
        evals = sum(self.hooks.eval_seconds) - self.eval0
        tracked = sum(tr.seconds for tr in self.runs) - self.track0
        return self.before + max(0.0, wall - evals - tracked)


class _Checkpoints:
    """The group's checkpoints: due by time or steps; each first flushes the runs' metrics
    (a resumed run skips points it already has), then writes the file atomically."""

    def __init__(
        self,
        group: _Group,
        learner: Any,
        evaluators: list[Evaluator],
        hooks: TrackingHooks,
        runs: list[tracking.TrackedRun],
        clock: _Clock,
    ) -> None:
        self.path, self.cfg, self.keys = group.path, group.head.checkpoint, group.keys
        self.clock = clock
        self.learner, self.evaluators, self.hooks, self.runs = learner, evaluators, hooks, runs
        self.last = time.monotonic()
        self.good = 0
        """The step of the last checkpoint written (0: none yet)."""

    def due(self, step: int) -> bool:
        by_steps = self.cfg.every > 0 and step % self.cfg.every == 0
        by_time = self.cfg.seconds > 0 and time.monotonic() - self.last >= self.cfg.seconds
        return by_steps or by_time

    def save(self, step: int, loop: dict[str, Any]) -> None:
        for tr in self.runs:
            tr.flush()
            tr.heartbeat(force=True)
        state = {
            "format": checkpoint.FORMAT,
            "keys": list(self.keys),
            "loop": loop,
            "learner": self.learner.state_dict(),
            "evaluators": [ev.state_dict() for ev in self.evaluators],
            "eval_seconds": list(self.hooks.eval_seconds),
            "train_seconds": self.clock.seconds(),
            "spools": [str(tr.spool.root) if tr.spool else None for tr in self.runs],
        }
        self.last = time.monotonic()
        try:
            checkpoint.save(self.path, state)
        except CheckpointError as e:  # training goes on; the next checkpoint tries again
            resumes = f"step {self.good}" if self.good else "the start"
            log.warning("%s; training goes on, a stop now resumes from %s", e, resumes)
            return
        self.good = step
        log.debug("checkpoint at step %d: %s", step, self.path)


def _stored_summary(run: Any) -> dict[str, Any]:
    """The summary of a run kept from an earlier command, read back from the store."""
    m = {legacy_metric(k): v for k, v in run.data.metrics.items()}
    return {
        "run_id": run.info.run_id,
        "name": run.data.tags.get("mlflow.runName", run.info.run_id),
        "final_loss": m.get("final_loss", float("nan")),
        "final_reward": m.get("final_reward", float("nan")),
        "regime": run.data.tags.get(TAG_REGIME, "?"),
        "train_seconds": m.get("train_seconds", 0.0),
        "eval_seconds": m.get("eval_seconds", 0.0),
        "tracking_seconds": m.get("tracking_seconds", 0.0),
        "init_fingerprint": run.data.params.get("init_fingerprint", ""),
        "kept": True,
    }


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
                tr.heartbeat()  # at most every liveness.HEARTBEAT_SECONDS

    def on_eval(self, step: int, models: list[torch.nn.Module | None]) -> None:
        data: DistinctStates = self.data()
        for i, (tr, ev, net) in enumerate(zip(self.runs, self.evaluators, models, strict=True)):
            if net is not None:
                t = time.perf_counter()
                values = ev.at(step, net, data)
                self.eval_seconds[i] += time.perf_counter() - t
                tr.metrics(values, step)


def _finish(tr: tracking.TrackedRun, m: _Member) -> dict[str, Any]:
    """End-of-run measurements, artifacts and summary metrics of one run."""
    t = time.perf_counter()
    fin = m.evaluator.final(m.net, m.ended.data, m.final_loss)
    eval_seconds = m.eval_seconds + time.perf_counter() - t
    steps = m.cfg.train.steps
    tr.metrics(fin.metrics, steps)
    for key, points in fin.series.items():
        for i, v in points:
            tr.metric(key, v, i)
    tr.set_tags({TAG_REGIME: fin.regime, tracking.TAG_FINAL_FINGERPRINT: fingerprint(m.net)})
    log_outputs(tr, fin, m.net, m.ended.env.feature_dim, m.cfg)
    summary = {
        "final_loss": m.final_loss,
        "final_reward": fin.metrics["final_reward"],
        "regime": fin.regime,
        "train_seconds": m.ended.train_seconds,
        "eval_seconds": eval_seconds,
        "tracking_seconds": tr.seconds,
    }
    tr.metrics(
        {k: summary[k] for k in ("train_seconds", "eval_seconds", "tracking_seconds")}, steps
    )
    log.info(
        "%s: final loss %.3g, reward %.3g, regime %s, %.1f s training (run %s)",
        m.name,
        m.final_loss,
        fin.metrics["final_reward"],
        summary["regime"],
        m.ended.train_seconds,
        tr.run_id,
    )
    return {"run_id": tr.run_id, "name": m.name, **summary}


def name_of(cfg: Config, parent: Parent | None = None) -> str:
    """The MLflow run name of this config (docs/mlflow.md); a run started from another's model
    ends in `-from-{its method}`."""
    phi = cfg.method.phi if cfg.method.name == "residual" else None
    gamma = cfg.gamma if cfg.gamma != cfg.env.gamma else None
    name = tracking.run_name(cfg.method.name, cfg.seed, gamma, cfg.setting.name, phi)
    if parent is not None:
        name += f"-from-{parent.method or 'model'}"
    return name


def stage_of(parent: Parent | None) -> str:
    """The run's stage: "first", or "continuation" when it starts from another run's model."""
    return "first" if parent is None else "continuation"


def _tags(
    cfg: Config, parent: Parent | None, output_dir: str | None, i: int, k: int
) -> dict[str, str]:
    commit = tracking.git_commit()
    tags = {
        tracking.TAG_SWEEP: tracking.sweep_id(),
        tracking.TAG_COMMIT: commit,
        TAG_CODE_VERSION: identity.code_version(),
        TAG_CONFIG_HASH: identity.config_hash(flatten(cfg)),
        TAG_STAGE: stage_of(parent),
        "mlflow.source.git.commit": commit.removesuffix("+dirty"),
        "mlflow.source.name": "tdrg.train",
        "mlflow.source.type": "LOCAL",
        tracking.TAG_OUTPUT_DIR: output_dir or "",
    }
    if k > 1:
        tags[tracking.TAG_STACK] = f"{i + 1}/{k}"
    if cfg.experiment.name:
        tags[tracking.TAG_EXPERIMENT] = cfg.experiment.name
        tags[TAG_SEED_BASE] = str(cfg.experiment.seed_base)
        if cfg.experiment.study:
            tags[TAG_STUDY] = cfg.experiment.study
    if parent is not None and parent.run_id:
        tags[tracking.TAG_INIT_RUN] = parent.run_id
    return tags


def _net_params(net: torch.nn.Module, init: str, device: torch.device) -> dict[str, Any]:
    return {
        "init_fingerprint": init,
        "model.n_params": sum(p.numel() for p in net.parameters()),
        "device.resolved": str(device),
    }


def _log_dataset(tr: tracking.TrackedRun, cfg: Config, t: Transitions) -> None:
    """The run's data as an MLflow dataset input: name, content digest (the cache's), size."""
    name = f"{cfg.env.name}-{'replay' if cfg.setting.name == 'online' else 'offline'}"
    digest = content_digest(t.arrays())[:20]
    tr.dataset(name, digest, len(t), f"tdrg.envs:{cfg.env.name}.dataset")


def _data_params(t: Transitions, n_distinct: int) -> dict[str, int]:
    """Dataset size params (online: the replay buffer's content at the end)."""
    return {
        "data.size": len(t),
        "data.distinct_states": n_distinct,
        "data.n_episodes": int(t.episodes.max()) + 1 if len(t) else 0,
    }
