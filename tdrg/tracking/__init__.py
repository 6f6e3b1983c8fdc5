"""Tracking: MLflow runs (runs.py), their names (names.py), store set-up, liveness, the spool
when a server goes away and its replay, a run's files (artifacts.py).

`from tdrg import tracking` gives the runs API and every name, as before the package split."""

from tdrg.tracking.names import *  # noqa: F403
from tdrg.tracking.names import TrackingError, column, sqlite_path
from tdrg.tracking.runs import (
    ArtifactsMissing,
    Experiment,
    TrackedRun,
    config_yaml,
    experiment_id,
    git_commit,
    open_experiment,
    open_store,
    run_name,
    sweep_id,
)

__all__ = [
    "ArtifactsMissing",
    "Experiment",
    "TrackedRun",
    "TrackingError",
    "column",
    "config_yaml",
    "experiment_id",
    "git_commit",
    "open_experiment",
    "open_store",
    "run_name",
    "sqlite_path",
    "sweep_id",
]
