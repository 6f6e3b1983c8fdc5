"""`hydra/launcher=tdrg` (the default): parallel workers, and stacked ensembles where they pay.

Jobs that differ only in `seed` (same env, data, method, γ, hyper-parameters; offline) form a
group. A group whose members train faster stacked (`tdrg.trainers.ensemble.ensemble_fits`, or
`ensembles=always`) trains as one ensemble; every other job runs alone. Groups and single jobs
are spread over `n_jobs` worker processes (loky, the pool behind joblib). The workers start, and
import torch and tdrg, while the jobs are being planned. Either way each Hydra job keeps its own
job folder, config files, callbacks and MLflow run.
"""

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, configure_log, run_job, setup_globals
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from joblib import cpu_count
from omegaconf import DictConfig, OmegaConf, open_dict

log = logging.getLogger(__name__)


@dataclass
class TdrgLauncherConf:
    _target_: str = "hydra_plugins.tdrg_launcher.tdrg_launcher.TdrgLauncher"
    n_jobs: int = -1
    """Worker processes; -1: one per CPU core; 1: all in this process."""
    ensembles: str = "auto"
    """auto: stack a group where it is faster | always | never."""
    max_members: int = 16
    """Largest ensemble; bigger groups are split."""


ConfigStore.instance().store(
    group="hydra/launcher", name="tdrg", node=TdrgLauncherConf, provider="tdrg"
)


def _warm_up() -> int:
    """Import what every job needs, so a worker's first job does not wait for it."""
    import os

    import tdrg.run  # noqa: F401  (torch, mlflow, the trainers)

    return os.getpid()


def _pool(n_jobs: int) -> Any:
    """loky's reusable process pool of `n_jobs` workers (-1: one per core), each told to use
    its share of the cores in native thread pools, as joblib's loky backend does."""
    from joblib.externals.loky import get_reusable_executor

    cores = cpu_count()
    n = max(1, cores + 1 + n_jobs if n_jobs < 0 else n_jobs)
    share = str(max(1, cores // n))
    env = {k: share for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    return get_reusable_executor(max_workers=n, env=env), n


def _job_config(
    hydra_context: HydraContext, config: DictConfig, overrides: Sequence[str], idx: int
) -> DictConfig:
    sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
    with open_dict(sweep_config):
        sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
        sweep_config.hydra.job.num = idx
    return sweep_config


def _run(hydra_context: HydraContext, sweep_config: DictConfig, task: TaskFunction) -> JobReturn:
    HydraConfig.instance().set_config(sweep_config)
    return run_job(
        hydra_context=hydra_context,
        config=sweep_config,
        task_function=task,
        job_dir_key="hydra.sweep.dir",
        job_subdir_key="hydra.sweep.subdir",
    )


def execute_single(
    idx: int,
    overrides: Sequence[str],
    hydra_context: HydraContext,
    config: DictConfig,
    task_function: TaskFunction,
    singleton_state: dict[Any, Any],
) -> list[tuple[int, JobReturn]]:
    """One job through Hydra's own `run_job` (in a worker process)."""
    setup_globals()
    Singleton.set_state(singleton_state)
    return [
        (
            idx,
            _run(hydra_context, _job_config(hydra_context, config, overrides, idx), task_function),
        )
    ]


def execute_group(
    members: list[tuple[int, Sequence[str]]],
    hydra_context: HydraContext,
    config: DictConfig,
    singleton_state: dict[Any, Any],
) -> list[tuple[int, JobReturn]]:
    """Train a group as one ensemble, then close each member as its own Hydra job."""
    from tdrg.config import to_config
    from tdrg.run import run_group

    setup_globals()
    Singleton.set_state(singleton_state)
    job_cfgs = [_job_config(hydra_context, config, ov, idx) for idx, ov in members]
    tdrg_cfgs, dirs = [], []
    for jc in job_cfgs:
        HydraConfig.instance().set_config(jc)
        dirs.append(str((Path(jc.hydra.sweep.dir) / str(jc.hydra.sweep.subdir)).resolve()))
        task_cfg = OmegaConf.masked_copy(jc, [k for k in jc if k != "hydra"])
        tdrg_cfgs.append(to_config(task_cfg))
    log.info("training jobs %s as one ensemble", [idx for idx, _ in members])
    try:
        outcomes: list[Any] = run_group(tdrg_cfgs, dirs)
    except Exception as e:  # the shared part failed: every member fails with it
        outcomes = [e] * len(members)
    returns = []
    for (idx, _), jc, outcome in zip(members, job_cfgs, outcomes, strict=True):

        def replay(_: DictConfig, outcome: Any = outcome) -> Any:
            if isinstance(outcome, BaseException):
                raise outcome
            return outcome["final_loss"]

        returns.append((idx, _run(hydra_context, jc, replay)))
    return returns


class TdrgLauncher(Launcher):
    """Hydra launcher: worker processes, stacking compatible jobs into ensembles."""

    def __init__(self, n_jobs: int = -1, ensembles: str = "auto", max_members: int = 16) -> None:
        if ensembles not in ("auto", "always", "never"):
            raise ValueError(
                f"hydra.launcher.ensembles must be auto, always or never, got {ensembles!r}"
            )
        self.n_jobs = n_jobs
        self.ensembles = ensembles
        self.max_members = max_members
        self.config: DictConfig | None = None
        self.hydra_context: HydraContext | None = None
        self.task_function: TaskFunction | None = None

    def setup(
        self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig
    ) -> None:
        self.config = config
        self.hydra_context = hydra_context
        self.task_function = task_function

    def _plan(
        self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
    ) -> tuple[list, list]:
        """Split jobs into ensemble groups and single jobs (by their composed configs).

        Jobs whose overrides differ only in `seed` are candidates for one group. The first of
        them is composed; if it cannot stack, the rest are not composed at all (the common case
        on a CPU at paper width, where composing every job would delay the sweep)."""
        from tdrg.run import group_key

        singles: list[tuple[int, Sequence[str]]] = []
        groups: dict[str, list[tuple[int, Sequence[str]]]] = {}
        alone: set[tuple[str, ...]] = set()  # candidates whose first job cannot stack
        for i, ov in enumerate(job_overrides):
            idx = initial_job_idx + i
            key = None
            candidate = tuple(sorted(o for o in ov if o.split("=", 1)[0].lstrip("+~") != "seed"))
            if self.ensembles != "never" and candidate not in alone:
                try:
                    jc = _job_config(self.hydra_context, self.config, ov, idx)
                    key = group_key(
                        OmegaConf.masked_copy(jc, [k for k in jc if k != "hydra"]),
                        self.ensembles == "always",
                    )
                except Exception:  # a bad config fails in its own job, with its own message
                    key = None
                if key is None:
                    alone.add(candidate)
            if key is None:
                singles.append((idx, ov))
            else:
                groups.setdefault(key, []).append((idx, ov))
        batches = []
        for members in groups.values():
            if len(members) == 1:
                singles += members
                continue
            for s in range(0, len(members), self.max_members):
                batches.append(members[s : s + self.max_members])
        return singles, batches

    def launch(
        self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
    ) -> Sequence[JobReturn]:
        assert self.config is not None and self.hydra_context is not None
        assert self.task_function is not None
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        pool = None
        if self.n_jobs != 1:
            pool, n_workers = _pool(self.n_jobs)
            for _ in range(n_workers):
                pool.submit(_warm_up)
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        singles, groups = self._plan(job_overrides, initial_job_idx)
        log.info(
            "tdrg launcher: %d jobs (%d single, %d in %d ensembles), n_jobs=%d, sweep dir %s",
            len(job_overrides),
            len(singles),
            sum(map(len, groups)),
            len(groups),
            self.n_jobs,
            sweep_dir,
        )
        state = Singleton.get_state()
        tasks: list[tuple[Any, tuple[Any, ...]]] = [
            (execute_group, (g, self.hydra_context, self.config, state)) for g in groups
        ] + [
            (
                execute_single,
                (idx, ov, self.hydra_context, self.config, self.task_function, state),
            )
            for idx, ov in singles
        ]
        if pool is None:
            done = [fn(*args) for fn, args in tasks]
        else:
            futures = [pool.submit(fn, *args) for fn, args in tasks]
            done = [f.result() for f in futures]
        by_idx = dict(pair for chunk in done for pair in chunk)
        return [by_idx[initial_job_idx + i] for i in range(len(job_overrides))]
