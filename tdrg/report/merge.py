"""`python -m tdrg.report.merge --uri URI --study NAME --into docs/results/NAME`: a store's runs
of a study added to the study's committed results, which stay the record.

A study outlives its store: the runs a lost machine's store held are rows of the committed
`runs.csv`, and a new store (its plan restored from `plan.json`, `python -m tdrg.paper --study
NAME --results DIR`) trains only the runs the table lacks. Merging keeps every FINISHED row of
the table, adds the store's runs of keys the table has not FINISHED, and checks each key on both
sides number for number (a rerun that differs is an error: nothing is written). The study is
then judged over the merged table with rejudge's rules (the report's, on the same quantities),
and `runs.csv` and `verdicts.json` are written anew; `plan.json` must be the store's plan.
"""

from __future__ import annotations

import io
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from tdrg.report import export, query, rejudge, verdicts
from tdrg.report import groups as groups_mod
from tdrg.report.query import ReportError
from tdrg.tracking import TrackingError, committed, open_store, studies
from tdrg.tracking.names import TAG_STUDY, column

FINISHED = "FINISHED"


@dataclass(frozen=True)
class Merged:
    """What a merge did: the rows kept from the table, added from the store, checked on both
    sides (all equal, or the merge is refused), and the merged table."""

    kept: int
    added: int
    checked: int
    table: pd.DataFrame


def _numbers(table: pd.DataFrame) -> list[str]:
    return [c for c in table.columns if c not in rejudge.STRINGS and c != "counted"]


def _same(a: object, b: object) -> bool:
    fa, fb = float(a), float(b)  # type: ignore[arg-type]
    return (math.isnan(fa) and math.isnan(fb)) or fa == fb


def differences(old: pd.Series, new: pd.Series, columns: list[str]) -> list[str]:
    """'final_loss 2.7e-10 != 2.8e-10' for each number (and the evaluation history) that a
    rerun of one run key does not reproduce exactly."""
    out = [f"{c} {old[c]} != {new[c]}" for c in columns if not _same(old[c], new[c])]
    if str(old.get("eval_reward", "")) != str(new.get("eval_reward", "")):
        out.append("eval_reward differs")
    return out


def _relabel(table: pd.DataFrame) -> pd.DataFrame:
    """Each group's label names the seeds of its merged runs ('seeds 5000-5079')."""
    table = table.copy()
    for key, part in table[table["group"].fillna("") != ""].groupby("group"):
        seeds = groups_mod.seeds_of(part.rename(columns={"seed": "params.seed"}))
        parts = str(part["group_label"].iloc[0]).split(" · ")
        parts = [seeds if p.startswith("seeds ") else p for p in parts]
        table.loc[table["group"] == key, "group_label"] = " · ".join(parts)
    return table


def merge(old: pd.DataFrame, new: pd.DataFrame) -> Merged:
    """The committed table `old` with the store's rows `new`: old FINISHED rows stay, new rows
    fill the keys old has not FINISHED; a key FINISHED on both sides must agree exactly."""
    done = old[old["status"] == FINISHED].set_index("run_key")
    twice = done.index[done.index.duplicated()]
    if len(twice):
        raise ReportError(f"the table has two FINISHED rows of run key {twice[0]}")
    numbers = _numbers(old)
    checked, wrong = 0, []
    for _, row in new[new["status"] == FINISHED].iterrows():
        if row["run_key"] in done.index:
            checked += 1
            diff = differences(done.loc[row["run_key"]], row, numbers)
            if diff:
                wrong.append(f"{row['name']} ({row['run_key']}): {'; '.join(diff)}")
    if wrong:
        raise ReportError(
            f"{len(wrong)} reruns differ from the committed rows of their run key: "
            + " | ".join(wrong)
        )
    added = new[~new["run_key"].isin(done.index)]
    finished_new = set(added.loc[added["status"] == FINISHED, "run_key"])
    # an open row gives way to the store's run of its key, whatever that run's status now
    kept = old[(old["status"] == FINISHED) | ~old["run_key"].isin(set(new["run_key"]))]
    table = pd.concat([kept, added], ignore_index=True)  # columns of either side kept
    table = table.sort_values(["method", "seed"], key=lambda s: s.astype(str), kind="stable")
    return Merged(
        kept=int((kept["status"] == FINISHED).sum()),
        added=len(finished_new),
        checked=checked,
        table=_relabel(table.reset_index(drop=True)),
    )


def _write(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _committed(folder: Path, study: str) -> tuple[dict, pd.DataFrame | None]:
    """The folder's plan and run table (None before its first merge)."""
    try:
        plan = committed.plan(folder, study)
    except committed.CommittedError as e:
        raise ReportError(str(e)) from e
    if not (folder / "runs.csv").exists():
        return plan, None
    _, table, _ = rejudge.read(folder)
    return plan, table


def _store_table(uri: str, study: str) -> pd.DataFrame | None:
    """The store's runs of `study` as runs.csv rows (through CSV, read as the committed rows
    are: the same types, NaN where they have NaN); None when it has none."""
    store = query.load(uri)
    if store.runs.empty or column(TAG_STUDY) not in store.runs:
        return None
    mine = store.runs[store.runs[column(TAG_STUDY)] == study]
    if mine.empty:
        return None
    grs = [g for g in groups_mod.groups(store) if g.fields.get("study") == study]
    text = export.run_table(store, mine, grs).to_csv(index=False)
    return pd.read_csv(io.StringIO(text), dtype={c: str for c in rejudge.STRINGS})


def merge_into(uri: str, study: str, folder: Path) -> Merged:
    """Merge the store's runs of `study` into its results folder and judge it anew there."""
    plan, old = _committed(folder, study)
    try:
        declared = studies.load(open_store(uri, write=False), study)
    except TrackingError as e:
        raise ReportError(str(e)) from e
    if declared != plan:
        raise ReportError(
            f"the store's plan of {study!r} is not {folder}/plan.json: "
            "restore it with python -m tdrg.paper --study NAME --results FOLDER"
        )
    new = _store_table(uri, study)
    if old is None and new is None:
        raise ReportError(f"no runs of {study!r} yet, in {uri} or in {folder}")
    old = new.iloc[0:0] if old is None else old
    m = merge(old, old.iloc[0:0] if new is None else new)
    rows = [verdicts.as_row(v) for v in rejudge.rejudge(plan, m.table)]
    tmp = folder / "runs.csv.tmp"
    m.table.to_csv(tmp, index=False)
    tmp.replace(folder / "runs.csv")
    _write(folder / "verdicts.json", json.dumps(rows, indent=1, ensure_ascii=False) + "\n")
    return m


def main(argv: list[str] | None = None) -> int:
    p = export.study_parser("python -m tdrg.report.merge", __doc__)
    p.add_argument("--into", required=True, type=Path, help="the study's results folder")
    a = p.parse_args(argv)
    m = query.or_line("tdrg.report.merge", merge_into, a.uri, a.study, a.into)
    if m is None:
        return 1
    finished = int((m.table["status"] == FINISHED).sum())
    print(
        f"{a.into}: {m.kept} FINISHED runs kept, {m.added} added from the store, {m.checked} "
        f"rerun and equal; {len(m.table)} runs ({finished} FINISHED), judged anew"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
