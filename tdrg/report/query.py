"""Reads from an MLflow store: the run table and metric histories (docs/mlflow.md, "What the
report relies on"). Nothing here touches training code."""

from __future__ import annotations

import sqlite3
import sys
import tempfile
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pandas as pd

from tdrg.tracking import studies
from tdrg.tracking.names import (
    OLD_TAGS,
    REPORT_EXPERIMENT,
    TAG_COMMIT,
    TAG_ENV,
    TAG_EXPERIMENT,
    TAG_METHOD,
    TAG_SCALE,
    TAG_SETTING,
    TAG_STUDY,
    TAG_SWEEP,
    column,
    legacy_metric,
    sqlite_path,
)

TAGGED_PARAMS = {TAG_ENV: "env.name", TAG_METHOD: "method.name", TAG_SETTING: "setting.name"}
TAGGED_PARAMS[TAG_SCALE] = "scale.name"
"""Tags older runs carried beside these params (a run now logs the params only): the report
reads the tag columns, filled from the params."""
ROBUSTNESS = "tables/robustness.csv"


T = TypeVar("T")


class ReportError(RuntimeError):
    """A condition the report states in one line (empty store, unknown experiment, ...)."""


def or_line(prog: str, fn: Callable[..., T], *args: Any) -> T | None:
    """fn(*args); on a ReportError its one line on stderr as `prog: ...`, and None."""
    try:
        return fn(*args)
    except ReportError as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return None


@dataclass
class Store:
    """Every tdrg run of a store that passes the filters, finished or not."""

    uri: str
    runs: pd.DataFrame
    """One row per run: run_id, status, params.*, tags.*, metrics.* (final values)."""
    histories: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = field(default_factory=dict)
    """run_id -> metric key -> (steps, values), finished runs only."""
    plans: dict[str, dict] = field(default_factory=dict)
    """study name -> its declared plan (tdrg/report/study.py), for every study the runs name."""

    def history(self, run_id: str, key: str) -> tuple[np.ndarray, np.ndarray]:
        empty = (np.zeros(0, dtype=np.int64), np.zeros(0))
        return self.histories.get(run_id, {}).get(key, empty)


def bulk_histories_sqlite(
    db: Path, run_ids: list[str]
) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Every metric history of `run_ids` in one read-only query over the `metrics` table.

    Per (run, key, step) the point with the latest timestamp is kept (MLflow's own rule for the
    latest value); `is_nan` points are NaN; ±inf come back as MLflow stores them (±float max),
    exactly what `MlflowClient.get_metric_history` returns.
    """
    out: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = defaultdict(dict)
    if not run_ids:
        return out
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        con.execute("CREATE TEMP TABLE want (id TEXT PRIMARY KEY)")
        con.executemany("INSERT OR IGNORE INTO want VALUES (?)", [(r,) for r in run_ids])
        df = pd.read_sql_query(
            "SELECT m.run_uuid AS run, m.key AS key, m.step AS step, m.timestamp AS ts, "
            "m.value AS value, m.is_nan AS is_nan FROM metrics m JOIN want w ON m.run_uuid = w.id",
            con,
        )
    finally:
        con.close()
    if df.empty:
        return out
    df.loc[df["is_nan"].astype(bool), "value"] = np.nan
    df = df.sort_values(["run", "key", "step", "ts"], kind="stable")
    df = df.drop_duplicates(["run", "key", "step"], keep="last")
    runs, keys = df["run"].to_numpy(), df["key"].to_numpy()
    steps, values = df["step"].to_numpy(np.int64), df["value"].to_numpy(float)
    change = np.flatnonzero((runs[1:] != runs[:-1]) | (keys[1:] != keys[:-1])) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(df)]])
    for s, e in zip(starts, ends, strict=True):
        out[runs[s]][legacy_metric(keys[s])] = (steps[s:e], values[s:e])
    return out


def histories_api(client, run_ids: list[str], keys_of) -> dict:
    """The same through `MlflowClient.get_metric_history` (a tracking server; slower)."""
    out: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = defaultdict(dict)
    for rid in run_ids:
        for key in keys_of(rid):
            pts = client.get_metric_history(rid, key)
            latest: dict[int, tuple[int, float]] = {}
            for m in pts:
                if m.step not in latest or m.timestamp >= latest[m.step][0]:
                    latest[m.step] = (m.timestamp, m.value)
            st = np.array(sorted(latest), dtype=np.int64)
            out[rid][legacy_metric(key)] = (st, np.array([latest[s][1] for s in st], dtype=float))
    return out


def load(
    uri: str,
    experiments: list[str] | None = None,
    sweep: str | None = None,
    commit: str | None = None,
    scale: str | None = None,
) -> Store:
    """Every tdrg run in `uri` (one search_runs; `experiments` narrows by tag), with the
    metric histories of the FINISHED ones."""
    import mlflow

    from tdrg.tracking import TrackingError, open_store

    db = sqlite_path(uri)
    if db is not None and not db.exists():
        raise ReportError(f"no MLflow store at {db} (run `make paper-quick` first)")
    try:  # a bad scheme or an unreachable server: one line in seconds, not MLflow's retries
        client = open_store(uri, write=False)
    except TrackingError as e:
        raise ReportError(str(e)) from e
    mlflow.set_tracking_uri(uri)
    exps = [e for e in client.search_experiments() if e.name != REPORT_EXPERIMENT]
    if not exps:
        return Store(uri, pd.DataFrame())
    runs = mlflow.search_runs(
        experiment_ids=[e.experiment_id for e in exps],
        filter_string=" and ".join(_filters(experiments, sweep, commit, scale)),
        output_format="pandas",
        max_results=200000,
    )
    runs = _tdrg_runs(legacy_columns(runs), experiments)
    store = Store(uri, runs)
    if runs.empty:
        return store
    done = runs.loc[runs["status"] == "FINISHED", "run_id"].tolist()
    if db is not None:
        store.histories = bulk_histories_sqlite(db, done)
    else:
        keys = {r: list(client.get_run(r).data.metrics) for r in done}
        store.histories = histories_api(client, done, lambda r: keys[r])
    _robustness_tables(client, store, done)
    store.plans = _plans(client, runs)
    return store


def legacy_columns(runs: pd.DataFrame) -> pd.DataFrame:
    """The run table in the report's vocabulary: `metrics.train/loss` read as `metrics.loss`
    (tdrg.tracking.names.legacy_metric, an older run's column filled in), the tags that older
    runs carried beside their params filled from the params (TAGGED_PARAMS)."""
    runs = runs.copy()
    for c in [c for c in runs.columns if c.startswith("metrics.")]:
        old = "metrics." + legacy_metric(c[len("metrics.") :])
        if old != c:
            runs[old] = runs[c].combine_first(runs[old]) if old in runs else runs[c]
            runs = runs.drop(columns=c)
    for tag, old in OLD_TAGS.items():
        if column(old) in runs:
            o = runs[column(old)]
            runs[column(tag)] = runs[column(tag)].fillna(o) if column(tag) in runs else o
    for tag, param in TAGGED_PARAMS.items():
        p = runs.get(f"params.{param}")
        if p is not None:
            runs[column(tag)] = runs[column(tag)].fillna(p) if column(tag) in runs else p
    return runs


def _plans(client, runs: pd.DataFrame) -> dict[str, dict]:
    """The declared plan of every study the runs are tagged with (a study tag without a plan
    in this store is left out: its runs are then judged as exploratory)."""
    names = runs.get(column(TAG_STUDY), pd.Series(dtype=object)).dropna()
    out = {}
    for name in sorted({n for n in names if isinstance(n, str) and n}):
        plan = studies.load(client, name)
        if plan is not None:
            out[name] = plan
    return out


def _robustness_tables(client, store: Store, done: list[str]) -> None:
    """The robustness curve of a run that logs it as the table `tables/robustness.csv` (alpha,
    draw, reward), read as the legacy `robust_reward` history (step = index into eval.alphas)."""
    draws = store.runs.set_index("run_id").get("params.eval.draws")
    for rid in done:
        if "robust_reward" in store.histories.get(rid, {}):
            continue
        if draws is None or str(draws.get(rid, "0")) in ("0", "nan", "None"):
            continue
        with tempfile.TemporaryDirectory() as d:
            try:
                table = pd.read_csv(client.download_artifacts(rid, ROBUSTNESS, d))
            except Exception:  # no such table (an older run, no robustness): no curve
                continue
        means = table.groupby("alpha", sort=False)["reward"].mean()
        steps = np.arange(len(means), dtype=np.int64)
        store.histories.setdefault(rid, {})["robust_reward"] = (steps, means.to_numpy(float))


def _filters(
    experiments: list[str] | None, sweep: str | None, commit: str | None, scale: str | None
) -> list[str]:
    """The search_runs filter clauses of the report's filters (every tdrg run when none:
    `_tdrg_runs` keeps those with a tdrg commit or experiment tag)."""
    filt = []
    if experiments and len(experiments) == 1:  # tags take = / != / LIKE, not IN
        filt = [f"tags.`{TAG_EXPERIMENT}` = {_quoted('--experiment', experiments[0])}"]
    if sweep:
        filt.append(f"tags.`{TAG_SWEEP}` = {_quoted('--sweep', sweep)}")
    if commit:
        filt.append(f"tags.`{TAG_COMMIT}` LIKE {_quoted('--commit', commit + '%')}")
    if scale:
        filt.append(f"params.`scale.name` = {_quoted('--scale', scale)}")
    return filt


def _quoted(flag: str, value: str) -> str:
    """`value` as a string of MLflow's filter language, which has no escapes: in the quotes
    it does not hold; one that holds both kinds cannot be searched for."""
    if "'" not in value:
        return f"'{value}'"
    if '"' not in value:
        return f'"{value}"'
    raise ReportError(f"{flag} {value!r}: a value with both ' and \" cannot be searched for")


def _tdrg_runs(runs: pd.DataFrame, experiments: list[str] | None) -> pd.DataFrame:
    """The runs that tdrg made (a commit or experiment tag), of `experiments` if given."""
    if not runs.empty:
        tagged = pd.Series(False, index=runs.index)
        for t in (TAG_COMMIT, TAG_EXPERIMENT):
            if column(t) in runs:
                tagged |= runs[column(t)].fillna("").astype(str) != ""
        runs = runs[tagged].reset_index(drop=True)
    if experiments and not runs.empty:
        runs = runs[runs[column(TAG_EXPERIMENT)].isin(experiments)].reset_index(drop=True)
    return runs
