"""The tracking layer's names: tags, batch limits and errors (the contract in docs/mlflow.md).

A leaf module: runs, spool, replay, liveness and store set-up import it, and it imports
nothing of tdrg, so whoever reads the store (tdrg/report) can take every name from here.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from urllib.parse import unquote

TAG_SWEEP = "tdrg.sweep"
TAG_COMMIT = "tdrg.git_commit"
"""The git commit the run was trained from ('+dirty' with changes, 'unknown' without git):
information only; what a run is rests on the next three (tdrg/identity.py)."""
TAG_CODE_VERSION = "tdrg.code_version"
"""A content hash of the modules that compute the numbers (docstrings and comments left out)."""
TAG_CONFIG_HASH = "tdrg.config_hash"
"""A hash of the numbers-defining config (no tracking, checkpoint or preset bookkeeping)."""
TAG_STAGE = "tdrg.stage"
"""first, or continuation (the run starts from another run's final model: `tdrg.init_run`)."""
TAG_REASON = "tdrg.status_reason"
TAG_OUTPUT_DIR = "tdrg.output_dir"
TAG_STACK = "tdrg.stacked"
TAG_EXPERIMENT = "tdrg.experiment"
TAG_INIT_RUN = "tdrg.init_run"
TAG_FINAL_FINGERPRINT = "tdrg.final_fingerprint"
PROCESS = "tdrg.process."
"""Tags that tie a run to the process that owns it, under one prefix (they help no reader)."""
TAG_RUN_KEY = PROCESS + "run_key"
TAG_RESUMED = "tdrg.resumed_from_step"
TAG_ENV = "tdrg.env"
TAG_METHOD = "tdrg.method"
TAG_SETTING = "tdrg.setting"
TAG_SCALE = "tdrg.scale"
TAG_SEED_BASE = "tdrg.seed_base"
"""On a preset's runs: the sweep's first seed (`experiment.seed_base`); the report keeps two
seed ranges of one config apart unless told to pool them (`--pool-seeds`)."""
TAG_STUDY = "tdrg.study"
"""On the runs of a declared confirmatory study (and on its plan's run): the study's name."""
TAG_REGIME = "tdrg.regime"
TAG_COMPUTE = "tdrg.compute"
"""The compute kind a run trained on (tdrg/run/compute.py): "cpu AVX512 mkl"; a run resumed on
another kind holds both, "cpu AVX2 mkl → cpu AVX512 mkl"."""
TAG_SPOOLED = "tdrg.spooled"
TAG_HOST = PROCESS + "host"
TAG_PID = PROCESS + "pid"
TAG_PID_STARTED = PROCESS + "pid_started"
TAG_HEARTBEAT = PROCESS + "heartbeat"
"""A count the owning process raises at every heartbeat (others watch it move, by their own
clock: tdrg/tracking/liveness.py)."""
TAG_MACHINE = PROCESS + "machine"
"""Boot id and PID namespace of the owning process: where its pid can be looked up."""
TAG_LEASE = PROCESS + "lease"
"""The epoch of the lease its owner holds on the run key (tdrg/tracking/lease.py)."""
IDENTITY_TAGS = (
    TAG_CODE_VERSION,
    TAG_CONFIG_HASH,
    TAG_STAGE,
    TAG_EXPERIMENT,
    TAG_SEED_BASE,
    TAG_STUDY,
    TAG_INIT_RUN,
    TAG_COMMIT,
)
"""What a run is (docs/mlflow.md), also set on its logged model."""
OLD_TAGS = {
    TAG_RUN_KEY: "tdrg.run_key",
    TAG_HOST: "tdrg.host",
    TAG_PID: "tdrg.pid",
    TAG_PID_STARTED: "tdrg.pid_started",
    TAG_HEARTBEAT: "tdrg.heartbeat",
}
"""Where stores written before the `tdrg.process.` prefix keep these tags (still read)."""
TAG_REPORT_KEY = "tdrg.report_key"
"""On a run of experiment tdrg-report: the hash of its filters and runs (a rebuild reuses it)."""
TAG_USER = "mlflow.user"
TAG_NOTE = "mlflow.note.content"
TAG_NOTE_SHA = "tdrg.note_sha256"
"""On an experiment: the sha256 of the description tdrg last wrote there. A description whose
hash differs was edited by a user, and tdrg never writes over it."""
REPORT_EXPERIMENT = "tdrg-report"
"""The experiment holding the report's runs (one per built report)."""
STUDIES_EXPERIMENT = "tdrg-studies"
"""The experiment holding each declared study's plan (tdrg/tracking/studies.py)."""
"""A run's (or experiment's) description in the MLflow UI."""
TAG_PARENT = "mlflow.parentRunId"
"""A sweep's job runs point to the sweep's parent run (the UI nests them)."""
TAG_VIEW = "mlflow.sharedViewState."
"""Prefix of an experiment tag holding a runs-table view the UI opens with `viewStateShareKey`."""
VIEW_KEY = "tdrg-comparison"
TAG_EXPERIMENT_KIND = "mlflow.experimentKind"
EXPERIMENT_KIND = "custom_model_development"
"""What the experiment holds, for MLflow (its kind once the UI's mode switch is off). The mode a
page opens in comes from the link's `workflowType`, else the browser's last choice (MLflow
3.18: docs/mlflow.md), not from this tag."""

METRIC_BATCH = 1000  # MLflow's limit of metrics per log_batch call
PARAM_BATCH = 100  # ... and of params
DATASET_RETRIES = 5
"""Two jobs logging one new dataset at the same moment race on its row; the loser retries."""


def current_user() -> str:
    """Who runs this (`mlflow.user`, the UI's User column)."""
    import getpass

    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return "unknown"


def tag_value(tags: dict[str, str], name: str) -> str | None:
    """Tag `name` of a run, also where an older store keeps it (OLD_TAGS)."""
    v = tags.get(name)
    return v if v is not None else tags.get(OLD_TAGS.get(name, ""))


# --- metric names. Training code (evaluation/, run/) passes the legacy flat names on the left;
# TrackedRun.metric logs them under the names on the right, grouped by prefix so that the UI's
# chart sections gather them. The report reads both (`legacy_metric`), so old stores report.
M_LOSS, M_REWARD = "train/loss", "eval/reward"
M_LOG10_LOSS = "train/log10_loss"
"""log10 of `train/loss` beside it at every point: MLflow's log axis labels 1e-9 and 1e-12 all
as "0", so TD's 1e-5 and RG's 1e-9 are told apart on this series' linear axis."""
M_FINAL_LOSS, M_FINAL_LOG10_LOSS = "final/loss", "final/log10_loss"
M_FINAL_REWARD = "final/reward"
TRAIN_METRICS = ("loss", "lr", "env_steps", "episodes", "episode_return", "buffer_fill")
EVAL_METRICS = (
    "reward",
    "success_rate",
    "episode_length",
    "V_T",
    "V_pT",
    "V_O",
    "n_T",
    "n_pT",
    "n_O",
    "vstar_distance",
    "vstar_distance_mdp",
    "policy_agreement",
    "weight_norm",
    "value_error",
    "pbe",
    "terminal_bsg_share",
)
BAIRD_FINALS = (
    "final_weight_norm",
    "weight_growth",
    "value_error_fall",
    "final_pbe",
    "pbe_fall",
    "ve_over_pbe",
)
"""The single numbers only a Baird run logs (weights, value error, projected Bellman error)."""
FINAL_METRICS = (
    "final_loss",
    "final_reward",
    "final_success_rate",
    "policy_success",
    "regime_bad",
    "regime_VO_below",
    "regime_VpT_below",
    "regime_VT_below",
    "goal_reached",
    "threshold",
    *BAIRD_FINALS,
    "slip_success_rate",
    "slip_success_optimal",
    "slip_success_gap",
    "slip_success_model",
    "slip_success_model_gap",
    "terminal_bsg_share_mean",
)
TIME_METRICS = ("train_seconds", "eval_seconds", "tracking_seconds")
NOT_LOGGED = ("robust_reward",)
"""Legacy series no longer logged as metrics: the robustness curve is the table
`tables/robustness.csv` and the figure `figures/robustness.png`, with alpha as their axis."""
PRECISION = ("reward", "success_rate", "final_reward", "final_success_rate", "episode_return")
"""Means of float32 returns: logged at the 7 significant digits they have (0.95, not
0.949999988)."""
LEGACY_METRICS: dict[str, str] = {
    **{k: f"train/{k}" for k in TRAIN_METRICS},
    **{k: f"eval/{k}" for k in EVAL_METRICS},
    **{k: f"final/{k.removeprefix('final_')}" for k in FINAL_METRICS},
    **{k: f"time/{k}" for k in TIME_METRICS},
}
"""Legacy name → logged name (V_s{i} → values/V_s{ii}, probe_* → final/probe_*: `metric_name`)."""
_NEW_TO_OLD = {v: k for k, v in LEGACY_METRICS.items()}
CELL_DIGITS = 2


def metric_name(legacy: str) -> str | None:
    """The name a legacy metric name is logged under (None: not logged as a metric)."""
    if legacy in NOT_LOGGED:
        return None
    if legacy in LEGACY_METRICS:
        return LEGACY_METRICS[legacy]
    if legacy.startswith("V_s") and legacy[3:].isdigit():
        return f"values/V_s{int(legacy[3:]):0{CELL_DIGITS}d}"
    if legacy.startswith("probe_"):
        return f"final/{legacy}"
    return legacy  # already a new name, or one this table does not know


def legacy_metric(name: str) -> str:
    """The legacy name of a logged metric (the report's vocabulary); legacy names map to
    themselves."""
    if name in _NEW_TO_OLD:
        return _NEW_TO_OLD[name]
    if name.startswith("values/V_s") and name[10:].isdigit():
        return f"V_s{int(name[10:])}"
    if name.startswith("final/probe_"):
        return name.removeprefix("final/")
    return name


EXACT = ("threshold",)
"""Constants of the config computed in float64 (r / (1 - gamma)): logged at 12 significant
digits (-0.2, not -0.19999999999999982)."""


def logged_value(legacy: str, value: float) -> float:
    """`value` at the precision the metric has (PRECISION, EXACT)."""
    if value != value or abs(value) == float("inf"):
        return value
    if legacy in PRECISION:
        return float(f"{value:.7g}")
    if legacy in EXACT:
        return float(f"{value:.12g}")
    return value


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


def error_chain(error: BaseException) -> Iterator[BaseException]:
    """`error` and every error it was raised from or during (`__cause__`, `__context__`,
    SQLAlchemy's `.orig`), each once: MLflow and SQLAlchemy wrap the error that says why."""
    seen: set[int] = set()
    stack: list[BaseException | None] = [error]
    while stack:
        e = stack.pop()
        if e is None or id(e) in seen:
            continue
        seen.add(id(e))
        yield e
        stack += [e.__cause__, e.__context__, getattr(e, "orig", None)]
