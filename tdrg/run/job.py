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
from tdrg.config import Config, InitConfig, ThenConfig, flatten, system_metrics_on
from tdrg.data.cache import content_digest
from tdrg.data.transitions import DistinctStates, Transitions, distinct
from tdrg.envs.base import PaperEnv
from tdrg.evaluation.evaluator import Evaluator
from tdrg.run import bounds, checkpoint, compute, registry, signals, torch_setup
from tdrg.run.failures import CheckpointError, JobFailed
from tdrg.run.trial import Trial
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
    store = tracking.open_experiment(cfg.tracking, system_metrics_on(cfg.tracking, cfg.scale.name))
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
    """Trials that share everything but the seed, found again in the store by their keys."""

    trials: list[Trial]
    path: Any
    """Where the group's checkpoint lives."""

    @property
    def head(self) -> Config:
        return self.trials[0].cfg

    @property
    def k(self) -> int:
        return len(self.trials)

    @property
    def keys(self) -> list[str]:
        return [t.key for t in self.trials]

    def runs(self) -> list[tracking.TrackedRun]:
        return [t.run for t in self.trials if t.run is not None]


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
    resumes = group.head.resume and all(t.reopen for t in group.trials)
    state = checkpoint.load_for(group.path, group.keys) if resumes else None
    _take_in_spools(job, group, state)
    _refuse_a_hole(job, group, state)
    nets = _nets(job, group)
    with ExitStack() as stack:
        _open_runs(job, group, stack)
        _log_start(group, job.device)
        learner = api.make_learner(
            group.head, job.env, nets, job.device, job.dtype, job.transitions, job.distinct_states()
        )
        stack.callback(learner.close)
        if learner.fixed_data:
            _log_data(group, learner, skip_resumed=True)
        for t in group.trials:
            measures = registry.measurements(job.env, t.cfg)
            t.evaluator = Evaluator(job.env, t.cfg, job.device, learner.fixed_data, measures)
        hooks = TrackingHooks(group.trials, learner.eval_data)
        resumed_at = _restore(state, learner, group)
        log.info(
            "%s%s: init %s, on %s%s",
            group.trials[0].name,
            f" (+{group.k - 1} stacked trials)" if group.k > 1 else "",
            group.trials[0].init,
            job.device,
            f", resumed at step {resumed_at}" if any(t.reopen for t in group.trials) else "",
        )
        clock = _Clock(state, group)
        saver = _Checkpoints(group, learner, clock)
        history = api.train(
            learner,
            group.head.train,
            hooks,
            group.head.eval.every,
            desc=group.trials[0].name,
            progress=job.progress,
            checkpoints=saver,
            resume=state["loop"] if state is not None else None,
            stop=signals,
        )
        if not learner.fixed_data:
            _log_data(group, learner, skip_resumed=False)
        ended = _Ended(job.env, learner.eval_data(), clock.seconds() / group.k)
        out = _finish_all(group, history.finals, ended)
    if not any(isinstance(r, BaseException) and store_fault(r) for r in out):
        checkpoint.remove(group.path)  # every run of the group has ended with its status
    return out  # a store fault left its runs KILLED: the checkpoint is what they resume from


def _find_group(
    job: _Job, members: list[Config], parents: list[Parent | None]
) -> tuple[_Group, list[dict[str, Any] | BaseException] | None]:
    """The group's trials with their names, keys and runs to reopen; and its summaries if all
    runs FINISHED earlier and `resume` keeps them."""
    head, k = members[0], len(members)
    trials = [
        Trial(
            m,
            p,
            name_of(m, p),
            identity.run_key(
                flatten(m), identity.code_version(), f"{i + 1}/{k}", m.experiment.name, stage_of(p)
            ),
            f"{i + 1}/{k}",
        )
        for i, (m, p) in enumerate(zip(members, parents, strict=True))
    ]
    group = _Group(trials, checkpoint.group_path(head.checkpoint.dir, [t.key for t in trials]))
    found = [job.store.find(t.key) for t in trials]
    if head.resume and all(f is not None and f.info.status == "FINISHED" for f in found):
        log.info(
            "%s: already FINISHED in run %s; kept (resume=false trains anew)",
            trials[0].name,
            found[0].info.run_id,
        )
        return group, [_stored_summary(f) for f in found]
    client = job.store.client
    for t in trials:  # RunBusy if a live process trains one; a gone one's run is KILLED now
        t.epoch = lease.claim(
            client, job.store.experiment_id, t.key, functools.partial(job.store.find, t.key), t.name
        )
    found = [job.store.find(t.key) for t in trials]
    # killed while its members were being finished: reopen the FINISHED ones too (their points
    # are kept, not logged twice) so that the group trains on without new runs beside them
    ended = head.resume and all(
        f is not None and f.info.status in ("KILLED", "FINISHED") for f in found
    )
    for t, f in zip(trials, found, strict=True):
        if head.resume and f is not None and (f.info.status == "KILLED" or ended):
            t.reopen = f.info.run_id
    return group, None


def _take_in_spools(job: _Job, group: _Group, state: dict[str, Any] | None) -> None:
    """Before a run resumes, the points it spooled while its server was gone (the checkpoint
    names the spools) go into the store, so that the resumed run skips them as its own."""
    spools = state.get("spools") if state is not None else None
    for t, root in zip(group.trials, spools or [], strict=False):
        if t.reopen and root:
            done = replay.take_in(Path(root), job.store.client, t.reopen)
            if done is not None:
                log.info(
                    "run %s: took in its spool %s (%d metric points, %d already there)",
                    t.reopen,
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
    for t, root in zip(group.trials, spools, strict=False):
        if not t.reopen or not root or (Path(root) / spool.EVENTS).is_file():
            continue
        points = job.store.client.get_metric_history(t.reopen, M_LOSS)
        last = max((p.step for p in points), default=-1)
        if last < step - every:
            raise CheckpointError(
                f"{t.name} (run {t.reopen}): the store holds {M_LOSS} up to step {last} and "
                f"its checkpoint is at step {step}, but the spool {root} that held the steps "
                "between is gone; replay it if it was moved (python -m tdrg.tracking replay "
                "FOLDER), or train the run anew with resume=false"
            )


def _nets(job: _Job, group: _Group) -> list[torch.nn.Module]:
    """The trials' networks (from their parents' models if any) on the device, each with its
    init fingerprint on its trial."""
    nets = api.build_nets(group.head, job.env, [t.cfg.seed for t in group.trials], job.dtype)
    for t, net in zip(group.trials, nets, strict=True):
        if t.parent is not None:
            start_from(net, t.parent)
        t.net = net.to(job.device)
        t.init = fingerprint(t.net)
    return [t.net for t in group.trials]


def _open_runs(job: _Job, group: _Group, stack: ExitStack) -> None:
    """Start (or reopen) each trial's run; each ends with a status when `stack` closes."""
    kind = compute.compute_kind(job.device)
    for i, t in enumerate(group.trials):
        tags = {
            **_tags(t.cfg, t.parent, job.output_dir, i, group.k),
            tracking.TAG_RUN_KEY: t.key,
            TAG_LEASE: str(t.epoch),
            TAG_COMPUTE: kind,
        }
        run = job.store.start_run(t.name, tags, t.reopen)
        t.run = stack.enter_context(run)
        job.opened.append(t.run.run_id)
        before = run.run.data.tags.get(TAG_COMPUTE) if run.resumed and run.run else None
        if compute.changed(before, kind):
            log.warning(
                "%s: trained so far on %s, resumes on %s: its numbers are no longer bitwise "
                "those of one uninterrupted run",
                t.name,
                before.split(" → ")[-1],
                kind,
            )
            run.set_tags({TAG_COMPUTE: f"{before} → {kind}"})


def _log_start(group: _Group, device: torch.device) -> None:
    """Each run's params (config, net, parent) and its config.yaml."""
    for t in group.trials:
        t.run.log_params({**applicable(flatten(t.cfg)), **_net_params(t.net, t.init, device)})
        if t.parent is not None:
            t.run.log_params({"init.parent_fingerprint": t.parent.fingerprint})
        t.run.text(tracking.config_yaml(t.cfg), "config.yaml")


def _log_data(group: _Group, learner: Any, skip_resumed: bool) -> None:
    """The data params and dataset input of each run: offline before training (a resumed run
    has them already), online at the end (the replay's content)."""
    t = learner.transitions()
    params = _data_params(t, len(learner.eval_data().states))
    for tr in group.runs():
        tr.log_params(params)
        if not (skip_resumed and tr.resumed):
            _log_dataset(tr, group.head, t)


def _restore(state: dict[str, Any] | None, learner: Any, group: _Group) -> int:
    """Load a checkpoint's learner and evaluators; tag reopened runs; the step resumed at."""
    if state is not None:
        learner.load_state_dict(state["learner"])
        for t, ev, secs in zip(
            group.trials, state["evaluators"], state["eval_seconds"], strict=True
        ):
            t.evaluator.load_state_dict(ev)
            t.eval_seconds = float(secs)
    resumed_at = int(state["loop"]["step"]) if state is not None else 0
    for tr in group.runs():
        if tr.resumed:
            tr.set_tags({tracking.TAG_RESUMED: resumed_at})
    return resumed_at


@dataclass(frozen=True)
class _Ended:
    """What every trial's end shares: the env, the states measured, its training seconds."""

    env: PaperEnv
    data: DistinctStates
    train_seconds: float


def _finish_all(
    group: _Group, finals: list[float | DivergedError], ended: _Ended
) -> list[dict[str, Any] | BaseException]:
    """End each trial's run in turn: its summary, or the error it failed with."""
    out: list[dict[str, Any] | BaseException] = []
    for i, (t, final) in enumerate(zip(group.trials, finals, strict=True)):
        for other in group.trials[i:]:  # trials still waiting their turn are alive too
            other.run.heartbeat()
        try:
            if isinstance(final, DivergedError):
                raise final
            out.append({**_finish(t, final, ended), "init_fingerprint": t.init})
        except Exception as e:
            t.run.fail(e)
            out.append(e)
    return out


class _Clock:
    """The group's training seconds: this process's wall time since training (re)started, less
    its evaluation and tracking time, plus what a resumed checkpoint had counted before (its
    restored `eval_seconds` hold the earlier segments' evaluation, so subtracting all of them
    from this segment's wall time made `time/train_seconds` negative after a resume)."""

    def __init__(self, state: dict | None, group: _Group) -> None:
        self.group = group
        self.before = float((state or {}).get("train_seconds", 0.0))
        self.t0 = time.perf_counter()
        self.eval0 = self._evals()
        self.track0 = self._tracked()

    def _evals(self) -> float:
        return sum(t.eval_seconds for t in self.group.trials)

    def _tracked(self) -> float:
        return sum(tr.seconds for tr in self.group.runs())

    def seconds(self) -> float:
        wall = time.perf_counter() - self.t0
        evals = self._evals() - self.eval0
        tracked = self._tracked() - self.track0
        return self.before + max(0.0, wall - evals - tracked)


class _Checkpoints:
    """The group's checkpoints: due by time or steps; each first flushes the runs' metrics
    (a resumed run skips points it already has), then writes the file atomically."""

    def __init__(self, group: _Group, learner: Any, clock: _Clock) -> None:
        self.group, self.cfg = group, group.head.checkpoint
        self.clock, self.learner = clock, learner
        self.last = time.monotonic()
        self.good = 0
        """The step of the last checkpoint written (0: none yet)."""

    def due(self, step: int) -> bool:
        by_steps = self.cfg.every > 0 and step % self.cfg.every == 0
        by_time = self.cfg.seconds > 0 and time.monotonic() - self.last >= self.cfg.seconds
        return by_steps or by_time

    def save(self, step: int, loop: dict[str, Any]) -> None:
        trials = self.group.trials
        for t in trials:
            t.run.flush()
            t.run.heartbeat(force=True)
        state = {
            "format": checkpoint.FORMAT,
            "keys": self.group.keys,
            "loop": loop,
            "learner": self.learner.state_dict(),
            "evaluators": [t.evaluator.state_dict() for t in trials],
            "eval_seconds": [t.eval_seconds for t in trials],
            "train_seconds": self.clock.seconds(),
            "spools": [str(t.run.spool.root) if t.run.spool else None for t in trials],
        }
        self.last = time.monotonic()
        try:
            checkpoint.save(self.group.path, state)
        except CheckpointError as e:  # training goes on; the next checkpoint tries again
            resumes = f"step {self.good}" if self.good else "the start"
            log.warning("%s; training goes on, a stop now resumes from %s", e, resumes)
            return
        self.good = step
        log.debug("checkpoint at step %d: %s", step, self.group.path)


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
    """The loop's hooks for a job: log each trial's metrics into its run, evaluate it."""

    def __init__(self, trials: list[Trial], data: Any) -> None:
        self.trials, self.data = trials, data

    def on_log(self, step: int, logs: list[dict[str, float] | None]) -> None:
        for t, values in zip(self.trials, logs, strict=True):
            if values is not None:
                t.run.metrics(values, step)
                t.run.heartbeat()  # at most every liveness.HEARTBEAT_SECONDS

    def on_eval(self, step: int, models: list[torch.nn.Module | None]) -> None:
        data: DistinctStates = self.data()
        for t, net in zip(self.trials, models, strict=True):
            if net is not None:
                s = time.perf_counter()
                values = t.evaluator.at(step, net, data)
                t.eval_seconds += time.perf_counter() - s
                t.run.metrics(values, step)


def _finish(t: Trial, final_loss: float, ended: _Ended) -> dict[str, Any]:
    """End-of-run measurements, artifacts and summary metrics of one trial's run."""
    tr = t.run
    s = time.perf_counter()
    fin = t.evaluator.final(t.net, ended.data, final_loss)
    eval_seconds = t.eval_seconds + time.perf_counter() - s
    steps = t.cfg.train.steps
    tr.metrics(fin.metrics, steps)  # queued first: they reach the store if an artifact fails
    for key, points in fin.series.items():
        for i, v in points:
            tr.metric(key, v, i)
    tr.set_tags({TAG_REGIME: fin.regime, tracking.TAG_FINAL_FINGERPRINT: fingerprint(t.net)})
    model_id = log_outputs(tr, fin, t.net, ended.env.feature_dim, t.cfg)
    if model_id is not None:
        tr.link_to_model(model_id, steps)  # the run's metrics at the model's step are its
    summary = {
        "final_loss": final_loss,
        "final_reward": fin.metrics["final_reward"],
        "regime": fin.regime,
        "train_seconds": ended.train_seconds,
        "eval_seconds": eval_seconds,
        "tracking_seconds": tr.seconds,
    }
    tr.metrics(
        {k: summary[k] for k in ("train_seconds", "eval_seconds", "tracking_seconds")}, steps
    )
    log.info(
        "%s: final loss %.3g, reward %.3g, regime %s, %.1f s training (run %s)",
        t.name,
        final_loss,
        fin.metrics["final_reward"],
        summary["regime"],
        ended.train_seconds,
        tr.run_id,
    )
    return {"run_id": tr.run_id, "name": t.name, **summary}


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
