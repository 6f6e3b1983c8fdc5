"""`python -m tdrg.report [--uri URI] [--experiment NAME ...] [--sweep ID] [--commit SHA]
[--scale quick|mid|paper] [--out report/] [--no-mlflow] [--plan]`: figures, statistics, verdicts."""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import pandas as pd

from tdrg import catalog
from tdrg.config import DEFAULT_STORE_URI
from tdrg.report import groups as groups_mod
from tdrg.report import query, stats, verdicts
from tdrg.report.claims import SCALES, ClaimsError
from tdrg.report.query import ReportError
from tdrg.tracking.names import TAG_EXPERIMENT, TAG_REASON, TAG_REPORT_KEY, column, sqlite_path


def parse(argv=None):
    p = argparse.ArgumentParser(prog="python -m tdrg.report", description=__doc__)
    p.add_argument("--uri", default=DEFAULT_STORE_URI, help="MLflow tracking URI")
    p.add_argument("--experiment", action="append", help="paper experiment (repeatable)")
    p.add_argument("--sweep", help="tdrg.sweep tag")
    p.add_argument("--commit", help="tdrg.git_commit prefix")
    p.add_argument("--scale", choices=SCALES, help="tdrg.scale tag")
    p.add_argument("--out", default="report", help="output folder (default report/)")
    p.add_argument(
        "--ui-url",
        default="",
        help="the MLflow UI its run links open (default: the tracking server for an http "
        "--uri, else make ui's http://127.0.0.1:5000)",
    )
    p.add_argument("--no-mlflow", action="store_true", help="do not log the report as a run")
    p.add_argument(
        "--pool-seeds",
        action="store_true",
        help="judge runs of one config from different seed bases as one group",
    )
    p.add_argument(
        "--plan", action="store_true", help="print the runs each claim needs (no store needed)"
    )
    p.add_argument(
        "--declare",
        metavar="STUDY",
        help="declare a confirmatory study before its runs: write its plan into the store "
        "(with --scale, --only and --seed-base), then run it with python -m tdrg.paper --study",
    )
    p.add_argument("--only", default="", help="with --declare: the study's experiments (a,b)")
    p.add_argument("--seed-base", type=int, help="with --declare: the study's first seed")
    p.add_argument(
        "--trials",
        type=int,
        help="with --declare: trials per method of every experiment (default: each preset's "
        "count at the scale); what an inconclusive row's 'needs N' asks for",
    )
    p.add_argument(
        "--if-new",
        action="store_true",
        help="with --declare: a study already declared with this very plan is kept (exit 0)",
    )
    return p.parse_args(argv)


def declare_text(args) -> str:
    """Declare the study of `args` in its store; what the plan says, in a few lines."""
    from tdrg.report import study
    from tdrg.tracking import TrackingError, open_store

    exps = [e for e in args.only.split(",") if e]
    if not (args.scale and exps and args.seed_base is not None and args.seed_base >= 0):
        raise ReportError("--declare needs --scale, --only and a --seed-base ≥ 0")
    if args.trials is not None and args.trials < 1:
        raise ReportError(f"--trials must be at least 1, got {args.trials}")
    plan = study.build_plan(args.declare, args.scale, exps, args.seed_base, args.trials)
    try:
        client = open_store(args.uri)
        if args.if_new and (old := study.same_as_declared(client, plan)):
            return old
        rid = study.declare(client, plan)
    except TrackingError as e:
        raise ReportError(str(e)) from e
    runs = sum(catalog.runs_per_trial(e["experiment"]) * e["trials"] for e in plan["experiments"])
    return (
        f"study {args.declare} declared (run {rid} of experiment tdrg-studies): "
        f"{plan['scale']} scale, {runs} runs on seeds from {plan['seed_base']}, "
        f"{plan['family']} claims in one family (≤ {plan['expected_false_verdicts']} false "
        f"verdicts expected at α = {plan['alpha']}), claims {plan['claims_sha256'][:12]}, "
        f"code {plan['code_version']}."
        + (
            f"\nOut of reach at the planned trials (judged, but 80 % power needs more runs): "
            f"{', '.join(plan['out_of_reach'])}."
            if plan["out_of_reach"]
            else ""
        )
        + f"\nRun it: python -m tdrg.paper --study {args.declare}"
    )


LEFT_OUT = {
    "repeated": "repeated by a later run with the same run key; only the latest counts",
}


def _reason(run) -> str:
    reason = run.get(column(TAG_REASON), "")
    return reason if isinstance(reason, str) else ""


def plan_text(claim_list) -> str:
    from tdrg.report import power

    rows = power.plan(claim_list)
    w = max(len(r[0]) for r in rows)
    lines = [
        "Runs (pairs for paired claims) at which each claim's test has 80 % power, at the "
        "paper's effect and at p < 0.05 / m, m the tests of a study of its experiment "
        "(Bonferroni: a lower bound on Holm's power; docs/report.md, 'How many runs would "
        "decide'):",
        "",
    ]
    lines += [f"  {cid:<{w}}  {kind:<11}  {what}" for cid, kind, what in rows]
    lines += [
        "",
        "Run more as a new confirmatory study on fresh seeds (never more trials in one group):",
        "  python -m tdrg.report --declare NAME --scale quick --only EXPERIMENT --seed-base B "
        "--trials N",
        "  python -m tdrg.paper --study NAME",
    ]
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
    from tdrg.report import beyond_figures, comparison, html

    t0 = time.perf_counter()
    filters = {
        k: getattr(args, k)
        for k in ("experiment", "sweep", "commit", "scale", "pool_seeds")
        if getattr(args, k, None)
    }
    claim_list, known = _claims(args)
    store = _store(args, filters)
    grs, claim_list = _groups(args, store, claim_list)
    vs, qs, grs, fam = verdicts.all_verdicts(store, claim_list, grs)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figs = paper_figures(store, grs, qs, known, out, claim_list)
    group_figs = per_group_figures(store, grs, out)
    summaries = {g.key: comparison.summary(g, qs[g.key]) for g in grs}
    counted, not_counted = groups_mod.counted(store)
    meta = {
        "uri": args.uri,
        "filters": json.dumps(filters) if filters else "none",
        "n_counted": len(counted),
        "n_diverged": int(groups_mod.diverged(counted).sum()) if len(counted) else 0,
        "seed": stats.SEED,
        "ui": ui_url(args),
    }
    counts = verdicts.tally(vs)
    page = html.page(meta, vs, figs, left_out_rows(not_counted), grs, fam, summaries, group_figs)
    page = beyond_figures.with_section(page, store, out)  # "Beyond the paper", before </body>
    (out / "index.html").write_text(html.inline_images(page, out))
    table = [verdict_row(v) for v in vs]
    (out / "verdicts.json").write_text(json.dumps(table, indent=1, ensure_ascii=False) + "\n")
    summary = {
        "verdicts": table,
        "counts": counts,
        "meta": meta,
        "seconds": time.perf_counter() - t0,
    }
    if not args.no_mlflow:
        summary["not_logged"] = log_if_writable(args, out, store, filters, counts)
    return summary


def log_if_writable(args, out: Path, store, filters, counts: dict[str, int]) -> str:
    """Log the report as a run unless the store refuses writes (a read-only store is one a
    reader may still report on): then '' becomes the one-line reason it was not logged."""
    from tdrg.tracking.names import TrackingError
    from tdrg.tracking.store_setup import check_writable, store_cause, store_fault

    db = sqlite_path(args.uri)
    try:
        if db is not None:
            check_writable(db, args.uri)  # before MLflow logs its own tracebacks
        log_to_mlflow(args, out, store, filters, counts)
    except TrackingError as e:
        return str(e)
    except Exception as e:
        if not store_fault(e):
            raise
        return f"tracking store {args.uri}: {store_cause(e)}"
    return ""


def ui_url(args) -> str:
    """The MLflow UI the report links: --ui-url, else the server an http store is, else the
    address `make ui` serves."""
    from tdrg.report.html import UI_URL

    if getattr(args, "ui_url", ""):
        return args.ui_url.rstrip("/")
    uri = str(args.uri)
    return uri.rstrip("/") if uri.startswith(("http://", "https://")) else UI_URL


def _claims(args) -> tuple[list, list[str]]:
    """Every claim and the experiments they name; ReportError on an unknown --experiment."""
    from tdrg.report import claims as claims_mod

    claim_list = claims_mod.load()
    known = sorted({c.experiment for c in claim_list})
    unknown = sorted(set(args.experiment or ()) - set(known))
    if unknown:
        raise ReportError(f"unknown experiment {', '.join(unknown)} (known: {', '.join(known)})")
    return claim_list, known


def _store(args, filters: dict) -> query.Store:
    """The store's tdrg runs under the filters; ReportError when there are none."""
    store = query.load(args.uri, None, args.sweep, args.commit, args.scale)
    if store.runs.empty:
        what = f" matching {filters}" if filters else ""
        raise ReportError(
            f"no tdrg runs in {args.uri}{what} (run `make demo` or `make paper-quick`, or check "
            "the filters)"
        )
    return store


def _groups(args, store: query.Store, claim_list: list) -> tuple[list, list]:
    """The store's groups and the claims to judge, narrowed to --experiment if given."""
    grs = groups_mod.groups(store, pool_seeds=args.pool_seeds)
    if args.experiment:
        grs = [g for g in grs if set(g.experiments) & set(args.experiment)]
        claim_list = [c for c in claim_list if c.experiment in args.experiment]
        if not grs:
            raise ReportError(f"no runs with the config of {', '.join(args.experiment)}")
    return grs, claim_list


def paper_figures(
    store, grs, qs, known: list[str], out: Path, claims_list: list
) -> list[tuple[str, str, str]]:
    """Draw the paper's figures into `out` (and Grid World's bad share over training, and
    the sensitivity study's): (name, png, caption) each."""
    from tdrg.report import bad_share, figures

    exp_runs, others = figure_runs(grs, known)
    older = sorted({v for vs_ in others.values() for v in vs_})
    figs = []
    for name, fn in figures.FIGURES.items():
        png = f"{name}.png"
        kwargs = {}
        if name == "F4" and "td_vs_rg_gridworld" in exp_runs:
            g = next(g for g in grs if "td_vs_rg_gridworld" in g.experiments)
            kwargs["q"] = qs[g.key].reset_index()
        cap = fn(store, exp_runs, out / png, **kwargs)
        if older:
            cap += (
                f" (Older versions not drawn: {', '.join(older)}; their verdicts are in the table.)"
            )
        figs.append((name, png, cap))
    return figs + bad_share.report_figures(store, grs, claims_list, out)


def per_group_figures(store, grs, out: Path) -> dict[str, list[tuple[str, str]]]:
    """Each group's comparison figures under out/groups/<key>/: (path in out, caption) each."""
    from tdrg.report import figures

    group_figs: dict[str, list[tuple[str, str]]] = {}
    for g in grs:
        gdir = out / "groups" / g.key
        gdir.mkdir(parents=True, exist_ok=True)
        drawn = figures.group_figures(store, g.runs, gdir)
        group_figs[g.key] = [(f"groups/{g.key}/{Path(p).name}", c) for _title, p, c in drawn]
    return group_figs


def left_out_rows(not_counted: pd.DataFrame) -> list[tuple]:
    """(run name, experiment, status, why) of every run that is not counted."""
    repeated = not_counted[not_counted["status"] == "FINISHED"]
    return [
        (
            r.get("tags.mlflow.runName", r["run_id"]),
            r.get(column(TAG_EXPERIMENT), ""),
            r["status"],
            LEFT_OUT["repeated"] if i in repeated.index else _reason(r),
        )
        for i, r in not_counted.iterrows()
    ]


def verdict_row(v) -> dict:
    """One row of verdicts.json (verdicts.as_row)."""
    return verdicts.as_row(v)


RUNS_READ = "runs_read.json"
"""The report run's table of the runs it read (MLflow's table artifact: the UI shows it)."""


def runs_read(runs: pd.DataFrame) -> pd.DataFrame:
    """run_id, experiment_id, name, status of every run the report read."""
    cols = {
        "run_id": "run_id",
        "experiment_id": "experiment_id",
        "tags.mlflow.runName": "name",
        "status": "status",
    }
    have = [c for c in cols if c in runs]
    return runs[have].rename(columns=cols).sort_values("run_id").reset_index(drop=True)


def log_to_mlflow(args, out: Path, store, filters, counts: dict[str, int]) -> str:
    """The report as a run of experiment tdrg-report; rebuilding the same report reuses its run."""
    from mlflow.tracking import MlflowClient

    from tdrg import tracking

    client = MlflowClient(args.uri)
    db = sqlite_path(args.uri)
    root = str(db.parent / "artifacts") if db is not None else None
    exp_id = tracking.experiment_id(client, query.REPORT_EXPERIMENT, root)
    ids = sorted(store.runs["run_id"])
    key = hashlib.sha256(json.dumps([filters, ids]).encode()).hexdigest()[:16]
    found = client.search_runs([exp_id], f"tags.`{TAG_REPORT_KEY}` = '{key}'", max_results=1)
    if found:
        rid = found[0].info.run_id
    else:
        rid = client.create_run(
            exp_id,
            run_name=f"report-{key[:8]}",
            tags={TAG_REPORT_KEY: key, "mlflow.source.name": "tdrg.report"},
        ).info.run_id
        client.log_param(rid, "filters", json.dumps(filters) or "{}")
        client.log_param(rid, "n_runs", len(ids))
        for k, n in counts.items():
            client.log_metric(rid, f"n_{k.replace(' ', '_')}", n)
        client.log_table(rid, runs_read(store.runs), RUNS_READ)
    commit = tracking.git_commit()
    client.set_tag(rid, tracking.TAG_COMMIT, commit)
    client.set_tag(rid, "mlflow.source.git.commit", commit.removesuffix("+dirty"))
    summary = ", ".join(f"{k} {n}" for k, n in counts.items())
    client.set_tag(rid, tracking.TAG_NOTE, f"The paper's claims over {len(ids)} runs: {summary}.")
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
        if args.declare:
            print(declare_text(args))
            return 0
        s = build(args)
    except (ReportError, ClaimsError) as e:
        print(f"tdrg.report: {e}", file=sys.stderr)
        return 1
    print(
        f"report: {Path(args.out) / 'index.html'} "
        f"({', '.join(f'{k} {x}' for k, x in s['counts'].items())}; "
        f"{s['seconds']:.1f} s)"
    )
    if s.get("not_logged"):
        print(f"tdrg.report: not logged as a run: {s['not_logged']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
