"""`python -m tdrg.report.export --uri URI --study NAME --out docs/results/NAME`: a study's
results as data, small enough to commit: its plan, its verdicts, and one row per run.

`runs.csv` holds each run's identity (run id, run key, code version, config hash, seed, method,
the preset it ran for, init fingerprint, status), every per-run quantity the claims read
(tdrg/report/quantities.py: the final metrics, trends, the reward at each noise scale, the Grid
World values) and its greedy reward at every evaluation (`eval_reward`, `step:value` pairs), and
where the report put it (`group`, `group_label`, `experiments`, `counted`), so a referee can
re-judge the study without the store or retraining: `python -m tdrg.report.rejudge DIR`
(tdrg/report/rejudge.py). `verdicts.json` is the report's rows for the study (judged by its
plan's claims); `plan.json` the plan as declared. Numbers are written at full precision: a
re-judgement is exact.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import pandas as pd

from tdrg.config import DEFAULT_STORE_URI
from tdrg.report import groups as groups_mod
from tdrg.report import quantities, query, verdicts
from tdrg.report.query import ReportError
from tdrg.tracking.names import (
    TAG_CODE_VERSION,
    TAG_CONFIG_HASH,
    TAG_EXPERIMENT,
    TAG_INIT_RUN,
    TAG_REASON,
    TAG_RUN_KEY,
    TAG_STUDY,
    column,
)

IDENTITY = {
    "run_id": "run_id",
    "tags.mlflow.runName": "name",
    "status": "status",
    column(TAG_RUN_KEY): "run_key",
    column(TAG_CODE_VERSION): "code_version",
    column(TAG_CONFIG_HASH): "config_hash",
    "params.seed": "seed",
    "params.method.name": "method",
    column(TAG_EXPERIMENT): "experiment",
    "params.init_fingerprint": "init_fingerprint",
    column(TAG_REASON): "status_reason",
    column(TAG_INIT_RUN): "init_run",
}
"""Store columns of a run's identity and their names in runs.csv."""
PLACE = ("group", "group_label", "experiments", "counted")
"""Where the report put each run: its group's key and label, the experiments the group was
matched to (`;`-joined), and 1 if it counts in the group's statistics (0: left out, e.g. KILLED)."""


def eval_history(store: query.Store, run_id: str) -> str:
    """The run's greedy reward at every evaluation, as `step:value` pairs."""
    steps, values = store.history(run_id, "reward")
    return " ".join(f"{int(s)}:{v:.6g}" for s, v in zip(steps, values, strict=True))


def placement(grs: list[groups_mod.Group]) -> dict[str, tuple[str, str, str, int]]:
    """run_id -> (group key, group label, experiments, counted) over the groups' runs."""
    out = {}
    for g in grs:
        where = (g.key, g.label, ";".join(g.experiments))
        left_out = g.excluded if g.excluded is not None else pd.DataFrame(columns=["run_id"])
        out.update({rid: (*where, 0) for rid in left_out["run_id"]})
        out.update({rid: (*where, 1) for rid in g.runs["run_id"]})
    return out


def run_table(
    store: query.Store, runs: pd.DataFrame, grs: list[groups_mod.Group] | None = None
) -> pd.DataFrame:
    """One row per run: identity, where the report put it, every claim quantity, the
    evaluation history."""
    have = [c for c in IDENTITY if c in runs]
    ident = runs[have].rename(columns=IDENTITY).reset_index(drop=True)
    at = placement(grs or [])
    none = ("", "", "", 0)
    place = pd.DataFrame([at.get(r, none) for r in runs["run_id"]], columns=list(PLACE))
    q = quantities.per_run(store, runs).drop(columns="run_id").reset_index(drop=True)
    table = pd.concat([ident, place, q], axis=1)
    table["eval_reward"] = [eval_history(store, r) for r in runs["run_id"]]
    return table.sort_values(["method", "seed"], key=lambda s: s.astype(str)).reset_index(drop=True)


def export(uri: str, study: str, out: Path) -> dict[str, int]:
    """Write plan.json, verdicts.json and runs.csv of `study` into `out`; what was written."""
    store = query.load(uri)
    if study not in store.plans:
        raise ReportError(f"no study {study!r} with runs in {uri}")
    mine = store.runs[store.runs.get(column(TAG_STUDY)) == study]
    grs = [g for g in groups_mod.groups(store) if g.fields.get("study") == study]
    vs, *_ = verdicts.all_verdicts(store, None, grs)
    rows = [verdicts.as_row(v) for v in vs if v.study == study]
    out.mkdir(parents=True, exist_ok=True)
    (out / "plan.json").write_text(json.dumps(store.plans[study], indent=1) + "\n")
    (out / "verdicts.json").write_text(json.dumps(rows, indent=1, ensure_ascii=False) + "\n")
    table = run_table(store, mine, grs)
    table.to_csv(out / "runs.csv", index=False)
    return {"runs": len(table), "finished": int((table["status"] == "FINISHED").sum())}


def study_parser(prog: str, description: str | None) -> argparse.ArgumentParser:
    """A study command's parser, --uri (the store) and --study NAME; MLflow's download bar off
    (it would cut into the command's lines)."""
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument("--uri", default=DEFAULT_STORE_URI)
    p.add_argument("--study", required=True)
    return p


def main(argv: list[str] | None = None) -> int:
    p = study_parser("python -m tdrg.report.export", __doc__)
    p.add_argument("--out", required=True, type=Path)
    a = p.parse_args(argv)
    n = query.or_line("tdrg.report.export", export, a.uri, a.study, a.out)
    if n is None:
        return 1
    print(f"{a.out}: {n['runs']} runs ({n['finished']} FINISHED), verdicts and plan of {a.study}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
