"""Hydra entry point: `python -m tdrg.train [-m] env=... method=... seed=...`."""

from __future__ import annotations

import os
import re
import signal
import sys
import traceback
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException, MissingConfigException
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from tdrg.config import register, to_config
from tdrg.run.failures import CheckpointError, JobFailed, WorkerDied
from tdrg.tracking.lease import RunBusy
from tdrg.tracking.spool import Unsent

CONF_DIR = str(Path(__file__).resolve().parent / "conf")
"""The configs ship inside the package (the checkout's top-level `conf/` links to them)."""

register()


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def main(dcfg: DictConfig) -> float:
    """Validate the composed config, then train it (its trials) into MLflow runs."""
    cfg = to_config(dcfg)  # raises ConfigError (one line) before any run exists
    from tdrg.run import progress, signals
    from tdrg.run.job import name_of, run  # heavy imports only once the config is known to be good

    signals.install()  # in a launcher's worker too: SIGTERM/SIGINT checkpoint, then KILLED

    hc = HydraConfig.get() if HydraConfig.initialized() else None
    output_dir = hc.runtime.output_dir if hc else None
    sweep_dir = hc.sweep.dir if hc and str(hc.mode) == "RunMode.MULTIRUN" else None
    bars = cfg.train.progress and progress.bars_allowed(hc)
    try:
        summaries = run(cfg, output_dir, progress=bars)
    except signals.Interrupted as e:
        if sweep_dir:
            progress.job_done(sweep_dir, [f"{name_of(cfg)} KILLED: {e}"])
        if signals.in_worker():  # its runs are closed: end the worker, its parent is waiting
            signals.exit_worker(e)
        raise
    except Exception as e:
        if sweep_dir:
            progress.job_done(sweep_dir, [f"{name_of(cfg)} FAILED: {_first_line(e)}"])
            if isinstance(e, Unsent):  # the sweep's last line: one replay for all its jobs
                raise e.in_sweep(sweep_dir) from e
        raise
    if sweep_dir:
        kept = all(s.get("kept") for s in summaries)
        progress.job_done(sweep_dir, [progress.summary_line(s) for s in summaries], kept=kept)
    return summaries[0]["final_loss"]


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0].strip() if text else type(e).__name__


def one_line(e: BaseException) -> str:
    """A bad input's reason in one line (Hydra and OmegaConf spread theirs over several)."""
    if isinstance(e, MissingConfigException) and e.options:
        where = (e.missing_cfg_file or "").split("/")[0] or "option"
        if where == "preset" and (line := missing_preset(e.missing_cfg_file, e.options)):
            return line
        return f"{_first_line(e)} (available {where}: {', '.join(sorted(e.options))})"
    line = _first_line(e)
    cause = e.__cause__
    if isinstance(cause, OmegaConfBaseException) and _first_line(cause) not in line:
        line = f"{line.rstrip('.')}: {_first_line(cause)}"
    return line


def missing_preset(missing: str, options: list[str]) -> str:
    """'no mid preset for offline gridworld (…); mid scale has: offline_cartpole_mid': a scale
    that only some (setting, env) pairs have; "" where the name is not setting_env_scale."""
    parts = missing.split("/", 1)[-1].split("_")
    if len(parts) != 3:
        return ""
    setting, env, scale = parts
    have = sorted(o for o in options if o.endswith(f"_{scale}"))
    if not have:
        return ""
    return (
        f"no {scale} preset for {setting} {env} (conf/preset/{setting}_{env}_{scale}.yaml); "
        f"{scale} scale has: {', '.join(have)}"
    )


class _QuietHydra:
    """stderr without Hydra's "Error executing job with overrides: [...]" line: the failure's
    own line follows it (and a sweep's progress names the job), so one line is said once."""

    NOISE = "Error executing job with overrides:"

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        if text.startswith(self.NOISE):
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def cli() -> None:
    """Run Hydra; print known failures as `tdrg: error: <reason>` and exit non-zero: 2 for bad
    input or an unusable store, 3 when the tracking server went away and runs were spooled
    (docs/server.md), 4 when another live process trains the run, 1 for a run that failed."""
    from tdrg.run import signals

    os.environ.setdefault("HYDRA_FULL_ERROR", "1")  # let errors reach us instead of Hydra's printer
    # workers ended by a signal leave semaphores that the resource tracker then warns about
    os.environ.setdefault("PYTHONWARNINGS", "ignore:resource_tracker:UserWarning")
    signals.install()
    sys.stderr = _QuietHydra(sys.stderr)
    try:
        main()
    except BaseException as e:
        if isinstance(e, KeyboardInterrupt):
            signals.stop_listening()  # the stop is under way: say it and exit 128 + signal
        else:  # a signal's line marks the parent KILLED
            from tdrg.tracking import sweeps

            sweeps.end_open()
        failed = JobFailed(e, [])
        if isinstance(e, JobFailed):  # the job's own error, and the runs it had opened
            e, failed = e.error, e
        sys.exit(_exit_code(e, failed))


def _exit_code(e: BaseException, failed: JobFailed) -> int:
    """Say why the command stopped, in one line (a traceback only for a run's own failure),
    and the exit code that goes with it."""
    if isinstance(e, SystemExit):  # a refusal has said its line already
        raise e
    from tdrg.run import signals
    from tdrg.tracking import TrackingError
    from tdrg.training.loop import DivergedError

    if isinstance(e, KeyboardInterrupt):
        from tdrg.run.shutdown import stopped_line

        signum = e.signum if isinstance(e, signals.Interrupted) else signal.SIGINT
        print(stopped_line(signum, getattr(e, "spooled", None)), file=sys.stderr)
        return 128 + signum
    if isinstance(e, Unsent):  # trained, but the runs' data is in a local spool, not in the store
        print(f"tdrg: error: {e}", file=sys.stderr)
        return 3
    if isinstance(e, (HydraException, OmegaConfBaseException, TrackingError)):
        print(f"tdrg: error: {one_line(e)}", file=sys.stderr)
        return 2
    if isinstance(e, RunBusy):  # another live process trains it: nothing was started here
        print(f"tdrg: error: {e}", file=sys.stderr)
        return 4
    if isinstance(e, WorkerDied | CheckpointError):
        print(f"tdrg: error: {e}", file=sys.stderr)
        return 1
    if isinstance(e, DivergedError):
        print(f"tdrg: error: run diverged ({e}); its MLflow run is marked FAILED", file=sys.stderr)
        return 1
    if not isinstance(e, Exception):
        raise e
    if isinstance(e, ValueError) and _from_hydra_command_line(e):  # e.g. -m with --cfg
        print(f"tdrg: error: {_first_line(e)} (see --hydra-help)", file=sys.stderr)
        return 2
    return _runtime_failure(e, failed)


def _runtime_failure(e: Exception, failed: JobFailed) -> int:
    """A run's failure: a server gone during a read (exit 2), a broken store or a folder
    refusing files in one line; anything else with its traceback. Each names what became of
    the job's runs."""
    from tdrg.tracking import spool
    from tdrg.tracking.store_setup import sqlite_error, store_cause, store_fault

    if spool.server_down(e):  # a read it cannot spool (finding the run, a parent's model)
        uri = re.search(r"https?://[^/\s]+", str(e))
        print(
            f"tdrg: error: tracking server {uri.group(0) if uri else ''} unreachable "
            f"({failed.where()}); run the same command once it answers",
            file=sys.stderr,
        )
        return 2
    if sqlite_error(e) is not None:  # the store broke under the run: its cause, no traceback
        line = f"tracking store failed: {store_cause(e)}"
        tail = "; run the same command once the store is fixed: it resumes from its checkpoint"
    elif isinstance(e, OSError) and e.filename and e.strerror:  # a folder that refuses files
        line = f"cannot write {e.filename}: {e.strerror}"
        tail = "; run the same command once there is room: it resumes" if store_fault(e) else ""
    else:
        traceback.print_exception(e)
        line, tail = f"{type(e).__name__}: {_first_line(e)}", ""
    print(f"tdrg: error: {line} ({failed.where()}){tail}", file=sys.stderr)
    return 1


def _from_hydra_command_line(e: BaseException) -> bool:
    """Whether Hydra raised `e` itself while reading its flags (a usage error, not a failure)."""
    tb = e.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return tb is not None and tb.tb_frame.f_code.co_name == "_run_hydra"


if __name__ == "__main__":
    cli()
