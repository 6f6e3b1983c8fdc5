"""Print a table of runs from the MLflow store: `python -m tdrg.summary [--last-sweep]`."""

from __future__ import annotations

import argparse
import sys

import pandas as pd

from tdrg.config import DEFAULT_STORE_URI
from tdrg.tracking import (
    TAG_COMMIT,
    TAG_REGIME,
    TAG_SWEEP,
    TrackingError,
    column,
    legacy_metric,
    open_store,
)

COLUMNS = {
    "tags.mlflow.runName": "run",
    "status": "status",
    "metrics.final_loss": "final_loss",
    "metrics.final_reward": "final_reward",
    "metrics.final_success_rate": "success",
    column(TAG_REGIME): "regime",
    "metrics.V_O": "V_O",
    "metrics.V_pT": "V_pT",
    "metrics.V_T": "V_T",
    "params.init_fingerprint": "init",
    "metrics.train_seconds": "train_s",
}


def runs_table(uri: str, sweep: str | None = None, last_sweep: bool = False) -> pd.DataFrame:
    """Runs of every experiment (optionally one sweep, or the newest) as a DataFrame."""
    import mlflow

    from tdrg.tracking.liveness import reap

    client = open_store(uri, write=False)
    try:
        reap(client)  # a run whose process is gone shows as KILLED, not RUNNING
    except Exception as e:  # a read-only store: show the runs as they are
        print(
            f"note: runs of gone processes not marked KILLED ({type(e).__name__})", file=sys.stderr
        )
    exps = [e.experiment_id for e in client.search_experiments()]
    if not exps:
        return pd.DataFrame(columns=list(COLUMNS.values()))
    mlflow.set_tracking_uri(uri)
    df = mlflow.search_runs(experiment_ids=exps, order_by=["start_time DESC"])
    if df.empty:
        return pd.DataFrame(columns=list(COLUMNS.values()))
    for c in [c for c in df.columns if c.startswith("metrics.")]:  # new names, read as old
        old = f"metrics.{legacy_metric(c[8:])}"
        if old != c:
            df[old] = df[c].combine_first(df[old]) if old in df else df[c]
            df = df.drop(columns=c)
    if column(TAG_COMMIT) in df:  # a sweep's parent run holds no results of its own
        df = df[df[column(TAG_COMMIT)].notna()]
    key = column(TAG_SWEEP)
    if last_sweep and key in df:
        sweep = df[key].iloc[0]
    if sweep is not None and key in df:
        df = df[df[key] == sweep]
    cols = [c for c in COLUMNS if c in df]
    return df[cols].rename(columns=COLUMNS).sort_values("run").reset_index(drop=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--uri", default=DEFAULT_STORE_URI, help="MLflow tracking URI")
    p.add_argument("--sweep", help="only runs with this tdrg.sweep tag")
    p.add_argument("--last-sweep", action="store_true", help="only the newest run's sweep")
    args = p.parse_args(argv)
    try:
        df = runs_table(args.uri, args.sweep, args.last_sweep)
    except TrackingError as e:
        print(f"tdrg: error: {e}", file=sys.stderr)
        return 2
    if df.empty:
        print("no runs in the store yet: run `python -m tdrg.train` first")
        return 0
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(df.to_string(index=False, float_format=lambda x: f"{x:.4g}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
