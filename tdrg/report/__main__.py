"""`python -m tdrg.report [--uri URI] [--experiment NAME ...] [--sweep ID] [--commit SHA]
[--scale quick|paper] [--out report/] [--no-mlflow]`: figures, statistics and verdicts."""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import pandas as pd

from tdrg.report import query, stats, verdicts
from tdrg.report.query import ReportError


def parse(argv=None):
    p = argparse.ArgumentParser(prog="python -m tdrg.report", description=__doc__)
    p.add_argument("--uri", default="sqlite:///mlruns/mlflow.db", help="MLflow tracking URI")
    p.add_argument("--experiment", action="append", help="tdrg.experiment tag (repeatable)")
    p.add_argument("--sweep", help="tdrg.sweep tag")
    p.add_argument("--commit", help="tdrg.git_commit prefix")
    p.add_argument("--scale", choices=("quick", "paper"), help="tdrg.scale tag")
    p.add_argument("--out", default="report", help="output folder (default report/)")
    p.add_argument("--no-mlflow", action="store_true", help="do not log the report as a run")
    return p.parse_args(argv)


REPEATED = "repeated by a later run with the same run key; only the latest counts"


def _reason(run) -> str:
    reason = run.get("tags.tdrg.status_reason", "")
    return reason if isinstance(reason, str) else ""


def build(args) -> dict:
    """Write the report folder; the summary dict (also logged)."""
    from tdrg import claims as claims_mod
    from tdrg.report import figures

    t0 = time.perf_counter()
    store = query.load(args.uri, args.experiment, args.sweep, args.commit, args.scale)
    filters = {
        k: getattr(args, k) for k in ("experiment", "sweep", "commit", "scale") if getattr(args, k)
    }
    if store.runs.empty:
        what = f" matching {filters}" if filters else ""
        raise ReportError(
            f"no tdrg paper-experiment runs in {args.uri}{what} "
            "(run `make paper-quick`, or check the filters)"
        )
    claim_list = claims_mod.load()
    if args.experiment:
        known = {c.experiment for c in claim_list}
        unknown = sorted(set(args.experiment) - known)
        if unknown:
            raise ReportError(
                f"unknown experiment {', '.join(unknown)} (known: {', '.join(sorted(known))})"
            )
        claim_list = [c for c in claim_list if c.experiment in args.experiment]
    vs, qs = verdicts.all_verdicts(store, claim_list)
    fin = verdicts.finished(store)
    grs = verdicts.groups(fin)
    # figures: per experiment, the group with the latest run (captions say which)
    exp_runs, others = {}, {}
    start = fin.groupby(verdicts.groups_key(fin))["start_time"].max() if len(fin) else None
    for g, runs in sorted(grs, key=lambda gr: start[gr[0]]):
        for e, r in runs.groupby("tags.tdrg.experiment"):
            if e in exp_runs:
                others.setdefault(e, []).append(exp_runs[e][1])
            exp_runs[e] = (r, g)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figs = []
    for name, fn in figures.FIGURES.items():
        png = f"{name}.png"
        kwargs = {}
        if name == "F4" and "td_vs_rg_gridworld" in exp_runs:
            kwargs["q"] = qs[exp_runs["td_vs_rg_gridworld"][1]]
        cap = fn(store, exp_runs, out / png, **kwargs)
        older = sorted({g for e, gs in others.items() for g in gs})
        if older:
            cap += (
                f" (Older groups not drawn: {', '.join(older)}; their verdicts are in the table.)"
            )
        figs.append((name, png, cap))
    done = store.runs["status"] == "FINISHED"
    repeated = verdicts.superseded(store.runs[done])
    left_out = [
        (
            r.get("tags.mlflow.runName", r["run_id"]),
            r.get("tags.tdrg.experiment", ""),
            r["status"],
            REPEATED if i in repeated.index else _reason(r),
        )
        for i, r in pd.concat([store.runs[~done], repeated]).iterrows()
    ]
    meta = {
        "uri": args.uri,
        "filters": json.dumps(filters) if filters else "none",
        "n_finished": len(fin),
        "groups": [g for g, _ in grs],
        "seed": stats.SEED,
        "n_resamples": stats.N_RESAMPLES,
    }
    from tdrg.report import html

    (out / "index.html").write_text(html.page(meta, vs, figs, left_out))
    table = [
        {
            "claim": v.claim.id,
            "figure": v.claim.figure,
            "group": v.group,
            "verdict": v.verdict,
            "ours": v.ours,
            "paper": v.paper,
        }
        for v in vs
    ]
    (out / "verdicts.json").write_text(json.dumps(table, indent=1, ensure_ascii=False) + "\n")
    summary = {"verdicts": table, "meta": meta, "seconds": time.perf_counter() - t0}
    if not args.no_mlflow:
        log_to_mlflow(args, out, store, filters, vs)
    return summary


def log_to_mlflow(args, out: Path, store, filters, vs) -> str:
    """The report as a run of experiment tdrg-report; rebuilding the same report reuses its run."""
    from mlflow.tracking import MlflowClient

    from tdrg import tracking

    client = MlflowClient(args.uri)
    db = query.sqlite_path(args.uri)
    root = str(db.parent / "artifacts") if db is not None else None
    exp_id = tracking.experiment_id(client, query.REPORT_EXPERIMENT, root)
    ids = sorted(store.runs["run_id"])
    key = hashlib.sha256(json.dumps([filters, ids]).encode()).hexdigest()[:16]
    found = client.search_runs([exp_id], f"tags.`tdrg.report_key` = '{key}'", max_results=1)
    if found:
        rid = found[0].info.run_id
    else:
        rid = client.create_run(
            exp_id,
            run_name=f"report-{key[:8]}",
            tags={"tdrg.report_key": key, "mlflow.source.name": "tdrg.report"},
        ).info.run_id
        client.log_param(rid, "filters", json.dumps(filters) or "{}")
        client.log_param(rid, "n_runs", len(ids))
        counts = {}
        for v in vs:
            counts[v.verdict] = counts.get(v.verdict, 0) + 1
        for k, n in counts.items():
            client.log_metric(rid, f"n_{k.replace(' ', '_')}", n)
    client.log_artifacts(rid, str(out))
    client.set_terminated(rid, "FINISHED")
    return rid


def main(argv=None) -> int:
    import os

    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    args = parse(argv)
    try:
        s = build(args)
    except ReportError as e:
        print(f"tdrg.report: {e}", file=sys.stderr)
        return 1
    n = {}
    for v in s["verdicts"]:
        n[v["verdict"]] = n.get(v["verdict"], 0) + 1
    print(
        f"report: {Path(args.out) / 'index.html'} "
        f"({', '.join(f'{k} {x}' for k, x in sorted(n.items()))}; "
        f"{s['seconds']:.1f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
