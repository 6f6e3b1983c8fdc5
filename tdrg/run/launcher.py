"""The sweep launcher (`hydra/launcher: tdrg_joblib`, the plugin in hydra_plugins/): Hydra's
joblib launcher, where one dead worker is not the whole sweep's end.

joblib's loky pool treats a worker killed from outside (the OOM killer's SIGKILL) as a broken
pool: it kills every other worker, healthy ones mid-run without a checkpoint, and drops the
jobs not started. Here `n_jobs` workers take the jobs one after another, each forked from the
sweep's parent once it has imported torch and MLflow (`worker_context`): a worker starts with
nothing to import and pays the store's opening once, not once per job. When one dies, its
job's runs are marked KILLED with the reason, a replacement is spawned for the jobs still to
come, the other workers go on, and the sweep then ends with one line that counts the dead
(`WorkerDied`); the same command resumes.
"""

from __future__ import annotations

import contextlib
import copy
import importlib
import logging
import multiprocessing
import os
import signal
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, JobStatus, configure_log, filter_overrides, setup_globals
from hydra_plugins.hydra_joblib_launcher._core import execute_job

from tdrg.run.failures import WorkerDied
from tdrg.run.shutdown import mark_worker_runs
from tdrg.tracking import fork_safe

log = logging.getLogger(__name__)


def _leave_fork_server() -> None:
    """Let go of the fork server's "alive" pipe, which a forked worker inherits (CPython keeps
    it in a private attribute of multiprocessing.forkserver): the server then ends with the
    sweep's parent, the worker is reparented, and signals.requested() sees its parent gone."""
    import multiprocessing.forkserver as fs

    server = getattr(fs, "_forkserver", None)
    fd = getattr(server, "_forkserver_alive_fd", None)
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)
        server._forkserver_alive_fd = None  # type: ignore[union-attr]


def _serve(conn: Connection) -> None:
    """A worker: run each job sent down `conn` and send its JobReturn back, until an empty
    message or the sweep's parent is gone (the pipe closed)."""
    import cloudpickle  # joblib's loky pickles jobs with it too (an MLflow dependency)

    _leave_fork_server()
    for s in (signal.SIGTERM, signal.SIGHUP):  # a forked worker had its parent's handlers:
        signal.signal(s, signal.SIG_DFL)  # it starts as a fork server's worker does
    signal.signal(signal.SIGINT, signal.default_int_handler)

    while True:
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError, KeyboardInterrupt):
            return  # between jobs nothing is open: a signal or a gone parent ends it here
        if not payload:
            return
        fn, args = cloudpickle.loads(payload)
        conn.send_bytes(cloudpickle.dumps(fn(*args)))


@dataclass
class _Worker:
    proc: Any
    conn: Connection
    idx: int = -1
    """The job it trains now (-1: idle)."""
    overrides: Sequence[str] = ()


def launch(
    launcher: Any, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
) -> Sequence[JobReturn]:
    """Hydra's joblib launch: `n_jobs` worker processes take the jobs in turn."""
    import cloudpickle  # joblib's loky pickles jobs with it too (an MLflow dependency)

    setup_globals()
    assert launcher.config is not None and launcher.hydra_context is not None
    configure_log(launcher.config.hydra.hydra_logging, launcher.config.hydra.verbose)
    n_jobs = int(launcher.joblib.get("n_jobs") or -1)
    n_jobs = (os.cpu_count() or 1) if n_jobs < 1 else n_jobs
    log.info("Launching %d jobs on %d worker processes", len(job_overrides), n_jobs)
    if worker_context().get_start_method() == "forkserver":
        import multiprocessing.forkserver

        multiprocessing.forkserver.ensure_running()  # its imports overlap the preflight
    state = Singleton.get_state()
    ctx, cfg, fn = launcher.hydra_context, launcher.config, launcher.task_function
    todo = [
        (idx, o, cloudpickle.dumps((execute_job, (idx, o, ctx, cfg, fn, state))))
        for idx, o in enumerate(job_overrides, start=initial_job_idx)
    ]
    for idx, overrides, _ in todo:
        log.info("\t#%d : %s", idx, " ".join(filter_overrides(overrides)))
    preflight(ctx.config_loader, cfg, job_overrides)
    returns = _run_all(todo, n_jobs)
    _explain_deaths(returns, len(todo))
    return [returns[idx] for idx, _, _ in todo]


def representatives(job_overrides: Sequence[Sequence[str]]) -> list[int]:
    """Indices of jobs that together hold every value the sweep gives each key, a `seed`'s
    only at its ends (the smallest and largest: where a range can go out of bounds)."""
    seeds = [int(v) for o in job_overrides for k, v in _pairs(o) if k == "seed" and _int(v)]
    ends = {str(min(seeds)), str(max(seeds))} if seeds else set()
    seen: set[tuple[str, str]] = set()
    out = []
    for i, o in enumerate(job_overrides):
        new = {(k, v) for k, v in _pairs(o) if k != "seed" or v in ends or not _int(v)} - seen
        if new or i == 0:
            out.append(i)
            seen |= new
    return out


def _pairs(overrides: Sequence[str]) -> list[tuple[str, str]]:
    return [tuple(o.split("=", 1)) for o in overrides if "=" in o]  # type: ignore[misc]


def _int(v: str) -> bool:
    return v.lstrip("-").isdigit()


def preflight(loader: Any, cfg: Any, job_overrides: Sequence[Sequence[str]]) -> None:
    """Compose and check, before any worker starts, the jobs that hold every value of the
    sweep (`representatives`): a bad value stops the sweep in seconds with its one line
    (ConfigError), not after every job has been spawned to refuse it."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict, read_write

    from tdrg.config import to_config

    here = HydraConfig.instance().cfg
    try:
        for i in representatives(job_overrides):
            job = loader.load_sweep_config(cfg, list(job_overrides[i]))
            with open_dict(job):  # as the job's own process will see it (Hydra's run_job)
                job.hydra.job.id, job.hydra.job.num = f"{job.hydra.job.name}_{i}", i
            HydraConfig.instance().set_config(job)
            task = copy.deepcopy(job)
            with read_write(task), open_dict(task):
                del task["hydra"]
            to_config(task)
    finally:
        HydraConfig.instance().cfg = here


PRELOAD = (
    "torch",
    "torch._dynamo",
    "torch.optim",
    "mlflow",
    "mlflow.pytorch",
    "mlflow.store.tracking.sqlalchemy_store",
    "hydra",
    "pandas",
)
"""What the sweep's parent (or fork server) imports once before it forks workers, so that each
starts in a fraction of a second instead of paying these imports (about 6 s here,
docs/performance.md) itself; the SQL store's module (SQLAlchemy, alembic: about 1 s more) is
what each worker's first opening of a local store imported."""


def worker_context() -> Any:
    """How the next worker starts. Forked from this process, once it has imported PRELOAD,
    where it runs no thread but the main one: the worker then starts in a fraction of a second
    with nothing to import (the store's pools hand it connections of its own: fork_safe). Else
    forked from multiprocessing's fork server, which imports PRELOAD once per sweep (a process
    with other threads is not forked); a fresh interpreter where neither exists. Each worker
    is a process of its own: a dead one is replaced, the others go on."""
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        for name in PRELOAD:
            importlib.import_module(name)
        if threading.active_count() == 1:
            fork_safe.install()
            return multiprocessing.get_context("fork")
    if "forkserver" not in methods:
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(PRELOAD))
    return ctx


def _run_all(todo: list[tuple[int, Sequence[str], bytes]], n_jobs: int) -> dict[int, JobReturn]:
    """The jobs on at most `n_jobs` workers, each taking the next job when it is done;
    a job whose worker died without an answer gets a FAILED return holding `WorkerDied`
    (message filled in later), and a new worker takes the jobs that dead one would have."""
    pending, idle, busy, out = list(todo), [], [], {}

    def spawn() -> _Worker:
        ctx = worker_context()
        here, there = ctx.Pipe()
        proc = ctx.Process(target=_serve, args=(there,), name="tdrg-worker")
        proc.start()
        there.close()
        return _Worker(proc, here)

    try:
        while pending or busy:
            while pending and len(busy) < n_jobs:
                w = idle.pop() if idle else spawn()
                idx, overrides, payload = pending[0]
                try:
                    w.conn.send_bytes(payload)
                except OSError:  # it died while idle: nothing of it is lost, spawn another
                    w.proc.join()
                    continue
                pending.pop(0)
                w.idx, w.overrides = idx, overrides
                busy.append(w)
            ready = wait([w.conn for w in busy] + [w.proc.sentinel for w in busy])
            for w in [w for w in busy if w.conn in ready or w.proc.sentinel in ready]:
                ret = _answer(w)
                if ret is None and w.proc.is_alive():
                    continue  # its answer is on the way
                busy.remove(w)
                if ret is not None:
                    out[w.idx] = ret
                    w.idx = -1
                    idle.append(w)
                else:
                    out[w.idx] = _died(w)
    finally:
        for w in idle:
            with contextlib.suppress(OSError):
                w.conn.send_bytes(b"")  # done: it returns
        for w in idle:
            w.proc.join(timeout=30)
    return out


def _answer(w: _Worker) -> JobReturn | None:
    import cloudpickle  # joblib's loky pickles jobs with it too (an MLflow dependency)

    try:
        if w.conn.poll():
            return cloudpickle.loads(w.conn.recv_bytes())
    except (EOFError, OSError):
        pass
    return None


def _died(w: _Worker) -> JobReturn:
    w.proc.join()
    code = w.proc.exitcode or 0
    ret = JobReturn(overrides=list(w.overrides), status=JobStatus.FAILED)
    if code > 128:  # ended itself after a signal (signals.exit_worker): its runs are closed
        try:
            name = signal.Signals(code - 128).name
        except ValueError:
            name = f"signal {code - 128}"
        names = mark_worker_runs(w.proc.pid, f"worker stopped by {name}", stopped=True)
        ret.return_value = WorkerDied(f"job #{w.idx}'s worker was stopped by {name}", names, True)
        return ret
    sig = -code if code < 0 else 0
    why = f"signal {sig} ({signal.Signals(sig).name})" if sig else f"exit code {code}"
    if sig == signal.SIGKILL:
        why += ", likely out of memory"
    names = mark_worker_runs(w.proc.pid, f"worker died: {why}")
    ret.return_value = WorkerDied(f"job #{w.idx}'s worker died: {why}", names)
    return ret


def _explain_deaths(returns: dict[int, JobReturn], total: int) -> None:
    """Each dead job's error says how the whole sweep went (the sweep raises the first)."""
    dead = [r for r in returns.values() if isinstance(r._return_value, WorkerDied)]
    ok = sum(r.status == JobStatus.COMPLETED for r in returns.values())
    for r in dead:
        r.return_value = r._return_value.counted(ok, len(dead), total)
