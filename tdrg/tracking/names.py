"""The tracking layer's names: tags, batch limits and errors (the contract in docs/mlflow.md).

A leaf module: runs, spool, replay, liveness and store set-up import it, and it imports
nothing of tdrg, so whoever reads the store (tdrg/report) can take every name from here.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import unquote

SWEEP_ENV = "TDRG_SWEEP_ID"
"""The environment variable holding the sweep id that every job of a sweep tags its runs with."""

TAG_SWEEP = "tdrg.sweep"
TAG_COMMIT = "tdrg.git_commit"
TAG_REASON = "tdrg.status_reason"
TAG_OUTPUT_DIR = "tdrg.output_dir"
TAG_STACK = "tdrg.stacked"
TAG_EXPERIMENT = "tdrg.experiment"
TAG_INIT_RUN = "tdrg.init_run"
TAG_FINAL_FINGERPRINT = "tdrg.final_fingerprint"
TAG_RUN_KEY = "tdrg.run_key"
TAG_RESUMED = "tdrg.resumed_from_step"
TAG_ENV = "tdrg.env"
TAG_METHOD = "tdrg.method"
TAG_SETTING = "tdrg.setting"
TAG_SCALE = "tdrg.scale"
TAG_SEED_BASE = "tdrg.seed_base"
"""On a preset's runs: the sweep's first seed (`experiment.seed_base`); the report keeps two
seed ranges of one config apart unless told to pool them (`--pool-seeds`)."""
TAG_REGIME = "tdrg.regime"
TAG_SPOOLED = "tdrg.spooled"
TAG_HOST = "tdrg.host"
TAG_PID = "tdrg.pid"
TAG_PID_STARTED = "tdrg.pid_started"
TAG_HEARTBEAT = "tdrg.heartbeat"
TAG_REPORT_KEY = "tdrg.report_key"
"""On a run of experiment tdrg-report: the hash of its filters and runs (a rebuild reuses it)."""
TAG_EXPERIMENT_KIND = "mlflow.experimentKind"
EXPERIMENT_KIND = "custom_model_development"
"""The MLflow UI opens experiments of this kind on their runs table (not the GenAI onboarding)."""

METRIC_BATCH = 1000  # MLflow's limit of metrics per log_batch call
PARAM_BATCH = 100  # ... and of params
DATASET_RETRIES = 5
"""Two jobs logging one new dataset at the same moment race on its row; the loser retries."""


class TrackingError(RuntimeError):
    """The tracking store cannot be used (unreachable server, bad URI)."""


def column(tag: str) -> str:
    """The column (and search-filter key) of a tag in `mlflow.search_runs`: `tags.<tag>`."""
    return f"tags.{tag}"


def sqlite_path(uri: str) -> Path | None:
    """The database file of a `sqlite:///...` URI, percent-decoded as SQLAlchemy reads it
    (`sqlite:///a%20b.db` is the file `a b.db`); None for any other URI."""
    if not uri.startswith("sqlite:///"):
        return None
    return Path(unquote(uri[len("sqlite:///") :]))
