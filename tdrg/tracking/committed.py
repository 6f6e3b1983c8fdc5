"""A study's committed results (`docs/results/NAME`) as the record a new store continues from.

A store can be lost with its machine; the plan (`plan.json`) and the FINISHED runs (`runs.csv`)
committed beside the code are not. `restore` writes the committed plan into a store that has
none (a store with another plan of that name is refused; a folder without a plan gets the
store's, to commit), and `remaining` says which seeds of
each method the table has not FINISHED yet, so a study resumes without retraining them
(`python -m tdrg.paper --study NAME --results DIR`; `python -m tdrg.report.merge` then adds the
new runs to the table).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from tdrg import catalog
from tdrg.tracking import studies

RESTORED_FROM = "tdrg.study.restored_from"
"""Tag of a plan run written from committed results, not declared in this store."""


class CommittedError(ValueError):
    """The committed results cannot be read or do not belong to this study."""


def plan(folder: Path, study: str) -> dict[str, Any]:
    """The committed plan of `study` in `folder`."""
    try:
        p = json.loads((folder / studies.PLAN).read_text())
    except (OSError, ValueError) as e:
        raise CommittedError(f"{folder}: no readable {studies.PLAN} ({e})") from e
    if p.get("study") != study:
        raise CommittedError(f"{folder}/{studies.PLAN} is the plan of {p.get('study')!r}")
    return p


def restore(client: Any, folder: Path, study: str) -> str:
    """Give the store and the folder the same plan: the committed plan written into a store
    without one, or the store's plan written into a folder without one ("" if both hold it
    already; else the line saying what was written)."""
    have = studies.load(client, study)
    if not (folder / studies.PLAN).exists():
        if have is None:
            raise CommittedError(
                f"no plan of {study!r} in the store or in {folder}: declare it first "
                f"(python -m tdrg.report --declare {study} ...)"
            )
        folder.mkdir(parents=True, exist_ok=True)
        (folder / studies.PLAN).write_text(json.dumps(have, indent=1) + "\n")
        return f"wrote the plan of {study} to {folder / studies.PLAN}: commit it"
    want = plan(folder, study)
    if have is not None:
        if have != want:
            raise CommittedError(
                f"the store's plan of {study!r} ({have.get('declared')}) is not "
                f"{folder}/{studies.PLAN} ({want.get('declared')})"
            )
        return ""
    rid = studies.write(client, want)
    client.set_tag(rid, RESTORED_FROM, str(folder / studies.PLAN))
    return f"restored the plan of {study} (declared {want['declared']}) from {folder}"


def _experiments(row: dict[str, str]) -> list[str]:
    """The presets a row ran for: its `experiment` tag, or (older tables) the experiments the
    report matched its group to."""
    if row.get("experiment"):
        return [row["experiment"]]
    return [e for e in (row.get("experiments") or "").split(";") if e]


CONTINUED = "then:"
"""Prefix of the method key under which `finished` counts a second stage's runs (rows with an
`init_run`: rg_then_td's `td-s7000-from-rg` counts as `then:td`)."""


def finished(folder: Path, code_version: str) -> dict[tuple[str, str], dict[int, int]]:
    """{(experiment, method): {seed: FINISHED rows}} of the committed table, for runs of
    `code_version`; a continuation's rows under `then:<method>`."""
    path = folder / "runs.csv"
    if not path.exists():
        return {}
    out: dict[tuple[str, str], dict[int, int]] = {}
    try:
        with path.open(newline="") as f:
            for row in csv.DictReader(f):
                if row["status"] != "FINISHED" or row["code_version"] != code_version:
                    continue
                method = row["method"]
                if row.get("init_run"):
                    method = CONTINUED + method
                for e in _experiments(row):
                    by_seed = out.setdefault((e, method), {})
                    by_seed[int(row["seed"])] = by_seed.get(int(row["seed"]), 0) + 1
    except (OSError, KeyError, ValueError) as e:
        raise CommittedError(f"{path}: not a study's run table ({e})") from e
    return out


def remaining(
    p: dict[str, Any], done: dict[tuple[str, str], dict[int, int]]
) -> list[tuple[str, str, list[int]]]:
    """Per experiment of plan `p` and set of methods, the seeds still to train:
    [('td_vs_rg_gridworld', 'td,rg', [5055, ...]), ('td_vs_rg_gridworld', 'rg', [5054])]. A
    (seed, method) is done when the table holds every run of it (a preset may sweep more); where
    the preset continues each run (rg_then_td), a seed whose continuations are not all there is
    trained again with all its methods (its finished first stage is then found, not retrained,
    in the same store, or retrained to the same numbers in a new one)."""
    out = []
    for e in p["experiments"]:
        name, methods = e["experiment"], list(e["methods"])
        per_method = max(1, catalog.jobs_per_trial(name) // max(1, len(methods)))
        then = catalog.continuation(name)
        lo, hi = e["seeds"]
        todo: dict[tuple[str, ...], list[int]] = {}
        for s in range(lo, hi + 1):
            left = tuple(m for m in methods if done.get((name, m), {}).get(s, 0) < per_method)
            if then and done.get((name, CONTINUED + then), {}).get(s, 0) < per_method * len(
                methods
            ):
                left = tuple(methods)
            if left:
                todo.setdefault(left, []).append(s)
        out += [(e["experiment"], ",".join(m), seeds) for m, seeds in todo.items()]
    return out
