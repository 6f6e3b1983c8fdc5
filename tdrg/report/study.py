"""A confirmatory study, declared before its runs: the plan written into the store first.

`python -m tdrg.report --declare NAME --scale S --only E1,E2 --seed-base B` writes the plan
(the claims file's hash, the code version, the scale, the seed base, each experiment's trials
and seeds, every claim that will judge them with its rule and its runs needed, the family size
and the expected number of false verdicts) as the run NAME of experiment `tdrg-studies`, with
`plan.json`, before anything trains. `python -m tdrg.paper --study NAME` then runs exactly that
plan, its runs tagged `tdrg.study`. A plan is refused when runs of its experiments already
exist on its seeds (no plan after the data), and when the study's name is taken.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

from tdrg import catalog, identity
from tdrg.report import claims as claims_mod
from tdrg.report import power
from tdrg.report.query import ReportError
from tdrg.tracking import studies
from tdrg.tracking.names import TAG_EXPERIMENT, TAG_SEED_BASE
from tdrg.tracking.runs import git_commit

ALPHA = 0.05


def claims_hash(path: Path | None = None) -> str:
    """The sha256 of the claims file's bytes: a plan records the claims it was judged by."""
    return claims_mod.file_hash(path)


def build_plan(
    name: str, scale: str, experiments: list[str], seed_base: int, trials: int | None = None
) -> dict[str, Any]:
    """The plan: what will run (each preset's trials at the scale, or `trials` for every one)
    and how every claim on it will be judged."""
    unknown = [e for e in experiments if catalog.preset(e) is None]
    if unknown:
        raise ReportError(
            f"unknown experiment {unknown[0]!r} (known: {', '.join(catalog.RUNNABLE)})"
        )
    runs = []
    for e in experiments:
        p = catalog.preset(e)
        preset_trials = p["trials"].get(scale)
        if preset_trials is None or scale not in p["params"]:
            raise ReportError(f"{e} has no {scale} scale")
        t = trials or preset_trials
        runs.append(
            {
                "experiment": e,
                "methods": p["methods"],
                "trials": t,
                "seeds": [seed_base, seed_base + t - 1],
            }
        )
    judged = [c for c in claims_mod.load() if c.experiment in catalog.within(experiments)]
    planned = {r["experiment"]: r["trials"] for r in runs}
    for parent in experiments:  # a preset swept within a planned one has its trials
        for child in catalog.SWEPT_WITHIN.get(parent, ()):
            planned.setdefault(child, planned[parent])
    tests = 2 * sum(1 for c in judged if c.kind != "conjunction")  # the study's Holm family
    rows = []
    for c in judged:
        need = power.need(c, None, tests)
        n = None if need is None else need.n
        no_effect = need is None or (n is None and "no " in need.basis)
        reachable = None if no_effect else (n is not None and n <= planned[c.experiment])
        rows.append(
            {
                **{k: v for k, v in dataclasses.asdict(c).items() if v not in ("", None, (), {})},
                "runs_needed": n,
                "power_basis": "" if need is None else need.basis,
                "reachable": reachable,
            }
        )
    return {
        "study": name,
        "declared": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "code_version": identity.code_version(),
        "commit": git_commit(),  # information: where to check the code out to resume
        "claims_sha256": claims_hash(),
        "scale": scale,
        "seed_base": seed_base,
        "experiments": runs,
        "claims": rows,
        "family": sum(1 for r in rows if r["kind"] != "conjunction"),
        "family_tests": tests,
        "out_of_reach": [r["id"] for r in rows if r["reachable"] is False],
        "alpha": ALPHA,
        "expected_false_verdicts": round(
            ALPHA * sum(1 for r in rows if r["kind"] != "conjunction"), 3
        ),
    }


def _used_seed_bases(client: Any, experiments: list[str]) -> set[int]:
    exps = [e.experiment_id for e in client.search_experiments()]
    if not exps:
        return set()
    used: set[int] = set()
    for e in experiments:  # tags take no IN (...) filter
        found = client.search_runs(exps, filter_string=f"tags.`{TAG_EXPERIMENT}` = '{e}'")
        used |= {int(r.data.tags.get(TAG_SEED_BASE, "0")) for r in found}
    return used


def declare(client: Any, plan: dict[str, Any]) -> str:
    """Log the plan before any of its runs (its run id); ReportError if the name is taken or
    the plan's experiments already have runs on its seed base."""
    name = plan["study"]
    if studies.find(client, name) is not None:
        raise ReportError(f"study {name!r} is already declared; choose another name")
    used = _used_seed_bases(client, [e["experiment"] for e in plan["experiments"]])
    if plan["seed_base"] in used:
        raise ReportError(
            f"seed base {plan['seed_base']} already has runs of these experiments (bases used: "
            f"{', '.join(map(str, sorted(used)))}): a plan comes before its data"
        )
    return studies.write(client, plan)


SAME = ("scale", "seed_base", "code_version", "claims_sha256", "experiments")


def same_as_declared(client: Any, plan: dict[str, Any]) -> str:
    """ "" if the study is not declared yet; its line if it is, with this very plan (what a
    rerun of `make paper-gridworld` meets); ReportError if it was declared otherwise."""
    old = studies.load(client, plan["study"])
    if old is None:
        return ""
    differ = [k for k in SAME if old.get(k) != plan[k]]
    if differ:
        raise ReportError(
            f"study {plan['study']!r} was declared with another {', '.join(differ)} "
            f"({old['declared']}): name a new study"
        )
    return f"study {plan['study']} already declared on {old['declared']}, with this plan"
