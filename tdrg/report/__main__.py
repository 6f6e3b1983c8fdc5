"""`python -m tdrg.report [--uri URI] [--experiment NAME ...] [--sweep ID] [--commit SHA]
[--scale quick|paper] [--out report/] [--no-mlflow] [--plan]`: figures, statistics, verdicts."""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import pandas as pd

from tdrg.report import query, stats, verdicts
from tdrg.report.claims import ClaimsError
from tdrg.report.query import ReportError


def parse(argv=None):
    p = argparse.ArgumentParser(prog="python -m tdrg.report", description=__doc__)
    p.add_argument("--uri", default="sqlite:///mlruns/mlflow.db", help="MLflow tracking URI")
    p.add_argument("--experiment", action="append", help="paper experiment (repeatable)")
    p.add_argument("--sweep", help="tdrg.sweep tag")
    p.add_argument("--commit", help="tdrg.git_commit prefix")
    p.add_argument("--scale", choices=("quick", "paper"), help="tdrg.scale tag")
    p.add_argument("--out", default="report", help="output folder (default report/)")
    p.add_argument("--no-mlflow", action="store_true", help="do not log the report as a run")
    p.add_argument(
        "--plan", action="store_true", help="print the runs each claim needs (no store needed)"
    )
    return p.parse_args(argv)


LEFT_OUT = {
    "repeated": "repeated by a later run with the same run key; only the latest counts",
}


def _reason(run) -> str:
    reason = run.get("tags.tdrg.status_reason", "")
    return reason if isinstance(reason, str) else ""


def plan_text(claim_list) -> str:
    from tdrg.report import power

    rows = power.plan(claim_list)
    w = max(len(r[0]) for r in rows)
    lines = [
        "Runs (pairs for paired claims) at which each claim's test has 80 % power, at the "
        "paper's effect (docs/report.md, 'How many runs would decide'):",
        "",
    ]
    lines += [f"  {cid:<{w}}  {kind:<11}  {what}" for cid, kind, what in rows]
    lines += ["", "Run more: python -m tdrg.train -m +experiment=NAME experiment.trials.quick=N"]
    return "\n".join(lines)


def figure_runs(grs, exps) -> tuple[dict, dict]:
    """Per experiment, the FINISHED runs of its latest code version's groups (figures draw
    those); the older versions left out of each figure."""
    exp_runs, others = {}, {}
    for e in exps:
        mine = [g for g in grs if e in g.experiments]
        if not mine:
            continue
        latest = max(mine, key=lambda g: g.runs["start_time"].max())
        ver = verdicts.version(latest)
        same = [g for g in mine if verdicts.version(g) == ver]
        runs = pd.concat([g.runs for g in same])
        exp_runs[e] = (runs[runs["status"] == "FINISHED"], ver)
        older = sorted({verdicts.version(g) for g in mine} - {ver})
        if older:
            others[e] = older
    return exp_runs, others


def build(args) -> dict:
    """Write the report folder; the summary dict (also logged)."""
    from tdrg.report import claims as claims_mod
    from tdrg.report import comparison, figures
    from tdrg.report import groups as groups_mod

    t0 = time.perf_counter()
    claim_list = claims_mod.load()
    known = sorted({c.experiment for c in claim_list})
    if args.experiment:
        unknown = sorted(set(args.experiment) - set(known))
        if unknown:
            raise ReportError(
                f"unknown experiment {', '.join(unknown)} (known: {', '.join(known)})"
            )
    store = query.load(args.uri, None, args.sweep, args.commit, args.scale)
    filters = {
        k: getattr(args, k) for k in ("experiment", "sweep", "commit", "scale") if getattr(args, k)
    }
    if store.runs.empty:
        what = f" matching {filters}" if filters else ""
        raise ReportError(
            f"no tdrg runs in {args.uri}{what} (run `make demo` or `make paper-quick`, or check "
            "the filters)"
        )
    grs = groups_mod.groups(store)
    if args.experiment:
        grs = [g for g in grs if set(g.experiments) & set(args.experiment)]
        claim_list = [c for c in claim_list if c.experiment in args.experiment]
        if not grs:
            raise ReportError(f"no runs with the config of {', '.join(args.experiment)}")
    vs, qs, grs, fam = verdicts.all_verdicts(store, claim_list, grs)
    exp_runs, others = figure_runs(grs, known)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figs = []
    for name, fn in figures.FIGURES.items():
        png = f"{name}.png"
        kwargs = {}
        if name == "F4" and "td_vs_rg_gridworld" in exp_runs:
            g = next(g for g in grs if "td_vs_rg_gridworld" in g.experiments)
            kwargs["q"] = qs[g.key].reset_index()
        cap = fn(store, exp_runs, out / png, **kwargs)
        older = sorted({v for vs_ in others.values() for v in vs_})
        if older:
            cap += (
                f" (Older versions not drawn: {', '.join(older)}; their verdicts are in the table.)"
            )
        figs.append((name, png, cap))
    # --- per-group figures -------------------------------------------------------------------
    # each group's comparison figures go under out/groups/<key>/
    group_figs: dict[str, list[tuple[str, str]]] = {}
    for g in grs:
        gdir = out / "groups" / g.key
        gdir.mkdir(parents=True, exist_ok=True)
        drawn = figures.group_figures(store, g.runs, gdir)
        group_figs[g.key] = [(f"groups/{g.key}/{Path(p).name}", c) for _title, p, c in drawn]
    summaries = {g.key: comparison.summary(g, qs[g.key]) for g in grs}
    counted, not_counted = groups_mod.counted(store)
    repeated = not_counted[not_counted["status"] == "FINISHED"]
    left_out = [
        (
            r.get("tags.mlflow.runName", r["run_id"]),
            r.get("tags.tdrg.experiment", ""),
            r["status"],
            LEFT_OUT["repeated"] if i in repeated.index else _reason(r),
        )
        for i, r in not_counted.iterrows()
    ]
    meta = {
        "uri": args.uri,
        "filters": json.dumps(filters) if filters else "none",
        "n_counted": len(counted),
        "n_diverged": int(groups_mod.diverged(counted).sum()) if len(counted) else 0,
        "seed": stats.SEED,
    }
    from tdrg.report import html

    page = html.page(meta, vs, figs, left_out, grs, fam, summaries, group_figs)
    (out / "index.html").write_text(page)
    table = [
        {
            "claim": v.claim.id,
            "figure": v.claim.figure,
            "group": v.group,
            "verdict": v.verdict,
            "ours": v.ours,
            "paper": v.paper,
            "reason": v.reason,
            "excluded": v.excluded,
            "needs": v.needs,
            "error": v.error,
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
        if args.plan:
            from tdrg.report import claims as claims_mod

            print(plan_text(claims_mod.load()))
            return 0
        s = build(args)
    except (ReportError, ClaimsError) as e:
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
