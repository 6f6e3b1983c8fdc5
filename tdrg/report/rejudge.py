"""`python -m tdrg.report.rejudge docs/results/NAME`: a study judged again from its exported
data alone — plan.json's claims over runs.csv's quantities, with the report's own rules, Holm
family and conjunctions — and compared, row by row, with the verdicts.json exported beside it.

A referee needs neither the store nor the training code: every rule reads only the per-run
quantities the table holds (tdrg/report/quantities.py), and each run's group is the report's
(`group`, `counted`). Exit 0 when every row's verdict and numbers agree, 1 otherwise (the rows
that differ are printed).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import pandas as pd

from tdrg.report import claims as claims_mod
from tdrg.report import groups as groups_mod
from tdrg.report import verdicts
from tdrg.report.export import IDENTITY, PLACE
from tdrg.report.query import ReportError, Store
from tdrg.tracking.names import TAG_METHOD, column

STRINGS = {*IDENTITY.values(), *PLACE, "eval_reward"} - {"counted"}
"""runs.csv columns that are text (the others are numbers)."""


def read(folder: Path) -> tuple[dict[str, Any], pd.DataFrame, list[dict[str, Any]]]:
    """The exported plan, run table and verdict rows of a study folder."""
    try:
        plan = json.loads((folder / "plan.json").read_text())
        rows = json.loads((folder / "verdicts.json").read_text())
        table = pd.read_csv(folder / "runs.csv", dtype={c: str for c in STRINGS})
    except (OSError, ValueError) as e:
        raise ReportError(f"{folder}: not an exported study ({e})") from e
    if "group" not in table:
        raise ReportError(
            f"{folder}/runs.csv has no `group` column: export it again with this tdrg "
            "(python -m tdrg.report.export --uri URI --study NAME --out FOLDER)"
        )
    return plan, table, rows


def groups_of(plan: dict[str, Any], table: pd.DataFrame) -> list[groups_mod.Group]:
    """The study's groups as the report formed them, rebuilt from the table's columns."""
    store_names = {v: k for k, v in IDENTITY.items()}
    out = []
    for key, part in table[table["group"].fillna("") != ""].groupby("group", sort=True):
        runs = part.rename(columns=store_names)
        runs[column(TAG_METHOD)] = runs["params.method.name"]
        first = part.iloc[0]
        fields = {
            "scale": plan["scale"],
            "study": plan["study"],
            "code": str(first["code_version"]),
            "seeds": str(plan["seed_base"]),
            "preset": "",
        }
        exps = [e for e in str(first["experiments"] or "").split(";") if e]
        counted = part["counted"] == 1
        g = groups_mod.Group(
            key=str(key),
            label=str(first["group_label"]),
            runs=runs[counted.to_numpy()].reset_index(drop=True),
            fields=fields,
            experiments=exps,
        )
        g.excluded = runs[~counted.to_numpy()].reset_index(drop=True)
        out.append(g)
    return out


def rejudge(plan: dict[str, Any], table: pd.DataFrame) -> list[verdicts.Verdict]:
    """Every row the report gives the study: its plan's claims over its groups, Holm over the
    study's family, then the conjunctions."""
    cal = claims_mod.calibrated()
    store = Store(uri="", runs=table, plans={plan["study"]: plan})
    quantity = [c for c in table.columns if c not in STRINGS and c != "counted"]
    out: list[verdicts.Verdict] = []
    for g in groups_of(plan, table):
        q = table.loc[table["group"] == g.key, ["run_id", *quantity]].set_index("run_id")
        out += verdicts.study_rows(plan, g, q.astype(float), store, cal)
    verdicts.apply_holm(out)
    for stored in plan["claims"]:
        c = claims_mod.from_plan(stored)
        if c.kind == "conjunction":
            out += verdicts.conjunctions(c, out)
    return out


def compare(stored: list[dict[str, Any]], again: list[verdicts.Verdict]) -> list[str]:
    """The rows whose verdict or numbers differ (and rows on one side only), one line each."""
    key = lambda r: (r["claim"], r["group"])  # noqa: E731
    before = {key(r): r for r in stored}
    now = {key(r): r for r in map(verdicts.as_row, again)}
    lines = []
    for k in sorted(before.keys() | now.keys()):
        a, b = before.get(k), now.get(k)
        if a is None or b is None:
            lines.append(f"{k[0]}: only {'now' if a is None else 'in verdicts.json'}")
        elif (a["verdict"], a["ours"]) != (b["verdict"], b["ours"]):
            lines.append(f"{k[0]}: {a['verdict']} ({a['ours']}) → {b['verdict']} ({b['ours']})")
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tdrg.report.rejudge", description=__doc__)
    p.add_argument("folder", type=Path, help="an exported study (docs/results/NAME)")
    a = p.parse_args(argv)
    try:
        plan, table, stored = read(a.folder)
    except ReportError as e:
        print(f"tdrg.report.rejudge: {e}", file=sys.stderr)
        return 1
    again = rejudge(plan, table)
    tally = verdicts.tally(again)
    print(
        f"{a.folder}: study {plan['study']}, {len(table)} runs, {len(again)} rows re-judged "
        f"({', '.join(f'{n} {k}' for k, n in tally.items())})"
    )
    for v in again:
        print(f"  {v.verdict:<13} {v.claim.id}  {v.ours}")
    differ = compare(stored, again)
    if differ:
        print(f"{len(differ)} rows differ from {a.folder}/verdicts.json:", *differ, sep="\n  ")
        return 1
    print(f"every row equals {a.folder}/verdicts.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
