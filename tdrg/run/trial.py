"""One trial of a job: a seed's config and everything the job learns of it on the way, from its
run key and lease to its network, MLflow run and evaluator, in one record (tdrg/run/job.py)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from tdrg.config import Config
from tdrg.evaluation.evaluator import Evaluator
from tdrg.run.warm_start import Parent
from tdrg.tracking.runs import TrackedRun


@dataclass
class Trial:
    """A trial's state, filled in as the job goes: found (name, key, run to reopen, lease),
    built (net, init), opened (run, evaluator), trained (eval_seconds)."""

    cfg: Config
    parent: Parent | None
    """The run whose final model it starts from (a continuation), or None."""
    name: str
    key: str
    place: str
    """Its place in the stack, "i/k"."""
    reopen: str | None = None
    """The run to reopen (resume), or None for a new run."""
    epoch: int = 0
    """The epoch of the lease this process holds on its run key."""
    net: torch.nn.Module | None = None
    init: str = ""
    """Its network's fingerprint at the start (before a resumed checkpoint is loaded)."""
    run: TrackedRun | None = None
    """Its MLflow run, once opened."""
    evaluator: Evaluator | None = None
    eval_seconds: float = 0.0
    """Seconds spent evaluating it so far (a resumed checkpoint's included)."""
