"""Sweep progress a person can read: one line per finished job with a count and an ETA.

Parallel jobs' progress bars would overwrite each other on one terminal line, so in a
parallel sweep each job prints one line when it ends instead, and the count of finished jobs
(kept in a file in the sweep folder, so it works under any launcher) gives rate and ETA.
"""

from __future__ import annotations

import logging
import math
import os
import time
from pathlib import Path
from typing import Any

from tdrg import handover

log = logging.getLogger("tdrg.sweep")

COUNTER = ".tdrg-finished"
KEPT, RAN = "kept", "ran"
"""A counter line's mark: the job's runs were FINISHED already, or it trained."""


def count_jobs(overrides: list[str]) -> int | None:
    """How many jobs the basic sweeper makes of these command-line overrides (None: unknown)."""
    try:
        from hydra.core.override_parser.overrides_parser import OverridesParser

        n = 1
        for o in OverridesParser.create().parse_overrides(overrides):
            if o.is_sweep_override():
                n *= len(list(o.sweep_string_iterator()))
        return n
    except Exception:  # another sweeper's syntax: show counts without a total
        return None


def sweep_overrides(params: dict[str, Any], overrides: list[str]) -> list[str]:
    """The basic sweeper's view: `hydra.sweeper.params`, then the command line's overrides
    (which replace a param of the same key)."""
    user = {o.split("=", 1)[0].lstrip("+~"): o for o in overrides if "=" in o}
    out = [user.pop(k.lstrip("+~"), f"{k}={v}") for k, v in params.items()]
    return out + list(user.values())


def start_sweep(params: dict[str, Any], overrides: list[str]) -> None:
    """Record the sweep's size and start time for its jobs (they inherit the environment)."""
    total = count_jobs(sweep_overrides(params, overrides))
    handover.put(jobs=int(total or 0), start=time.time())


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def job_done(sweep_dir: str | None, lines: list[str], kept: bool = False) -> None:
    """Count this job as finished and log its lines with the sweep's count, rate and ETA.

    A job `kept` (its runs FINISHED by an earlier command, nothing trained) counts towards the
    done jobs but not the rate: a resumed sweep's ETA is the jobs left at the pace of the jobs
    that trained, not of the ones skipped in a second."""
    done = ran = 0
    if sweep_dir:
        path = Path(sweep_dir) / COUNTER
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "a") as f:  # one short append per job: atomic under O_APPEND
            f.write(f"{os.getpid()} {KEPT if kept else RAN}\n")
        marks = path.read_text().splitlines()
        done, ran = len(marks), sum(not m.endswith(KEPT) for m in marks)
    total = int(handover.get("jobs", 0))
    start = float(handover.get("start", math.nan))
    elapsed = time.time() - start
    eta = elapsed / ran * (total - done) if ran and total else 0.0 if done == total else math.nan
    count = f"{done}/{total}" if total else f"{done}"
    tail = f" | {_clock(elapsed)} elapsed, ETA {_clock(eta)}" if total else ""
    for line in lines:
        log.info("[%s] %s%s", count, line, tail)


def summary_line(summary: dict[str, Any]) -> str:
    """`name FINISHED loss … reward … regime … 12.3 s` for one run's summary."""
    return (
        f"{summary['name']} FINISHED loss {summary['final_loss']:.3g} "
        f"reward {summary['final_reward']:.3g} regime {summary['regime']} "
        f"{summary['train_seconds'] + summary['eval_seconds']:.1f} s"
        + (", kept" if summary.get("kept") else "")
    )


def bars_allowed(hydra_cfg: Any | None) -> bool:
    """Per-job bars only where they cannot garble each other: a single run or a sequential
    (basic, or one-worker) launcher."""
    if hydra_cfg is None or str(hydra_cfg.mode) != "RunMode.MULTIRUN":
        return True
    launcher = hydra_cfg.launcher
    target = str(launcher.get("_target_", ""))
    return target.endswith("BasicLauncher") or launcher.get("n_jobs", -1) == 1
