"""How long `python -m tdrg.report` takes over a large store: a synthetic store of N runs.

    python benchmarks/report_speed.py [--runs 1000] [--points 50] [--store DIR] [--keep]

Builds (once; reused when --store already holds it) a SQLite store of N FINISHED runs shaped
like tdrg's (docs/mlflow.md): 40 % Grid World TD/RG pairs, 40 % Cart Pole pairs, 10 % RG -> TD
continuations (parent + child, tdrg.init_run), 10 % backward-semi, each with its params, tags,
final metrics and histories (loss at 4x the eval points, reward, V_s0..V_s14 or V_O/V_pT/V_T,
robust_reward per alpha). Then times the whole report (search_runs, the bulk metric read,
statistics, figures, index.html, the MLflow report run) and prints a table. Target: under a
minute for 1000 runs on this project's machine (docs/report.md has the measured numbers).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

LAYOUT = "['.....', '.....', 'STTTG']"
ALPHAS = [0.0, 0.01, 0.03, 0.1, 0.3, 1.0]


def _method(exp: str, i: int) -> str:
    """The method of the i-th synthetic run of an experiment: pairs alternate."""
    if exp == "bsg_gridworld":
        return "bsg"
    if exp == "rg_then_td":
        return "rg" if i % 2 == 0 else "td"
    return "td" if i % 2 == 0 else "rg"


def build(root: Path, runs: int, points: int) -> tuple[str, int]:
    from mlflow.entities import Metric, Param, RunTag
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{root / 'mlflow.db'}"
    client = MlflowClient(uri)
    rng = np.random.default_rng(0)
    exps = {e: client.create_experiment(e) for e in ("tdrg-gridworld", "tdrg-cartpole")}
    plan = (
        [("td_vs_rg_gridworld", "gridworld")] * int(0.4 * runs)
        + [("td_vs_rg_cartpole", "cartpole")] * int(0.4 * runs)
        + [("rg_then_td", "gridworld")] * int(0.1 * runs)
    )
    plan += [("bsg_gridworld", "gridworld")] * (runs - len(plan))
    n_points, t0 = 0, time.perf_counter()
    seeds: dict[str, int] = {}
    parents: list[str] = []
    for i, (exp, env) in enumerate(plan):
        method = _method(exp, i)
        seed = seeds.get(exp, 0) // 2 if method != "bsg" else seeds.get(exp, 0)
        seeds[exp] = seeds.get(exp, 0) + 1
        gamma = 0.95 if env == "gridworld" else 0.87
        tags = {
            "tdrg.experiment": exp,
            "tdrg.method": method,
            "tdrg.env": env,
            "tdrg.scale": "quick",
            "tdrg.git_commit": "0123456789ab",
            "tdrg.sweep": "sweep-synthetic",
            "mlflow.runName": f"{env}-{method}-g{gamma}-offline-s{seed}",
        }
        if exp == "rg_then_td" and method == "td":
            tags["tdrg.init_run"] = parents[-1]
        rid = client.create_run(exps[f"tdrg-{env}"], tags=tags).info.run_id
        if exp == "rg_then_td" and method == "rg":
            parents.append(rid)
        params = {
            "seed": seed,
            "method.name": method,
            "env.name": env,
            "gamma": gamma,
            "train.steps": 20000,
            "eval.alphas": str(ALPHAS),
            "init_fingerprint": f"f{exp}{seed}",
            **({"env.layout": LAYOUT} if env == "gridworld" else {}),
            **{f"train.p{j}": j for j in range(60)},  # a flattened config's worth of params
        }
        ms = []
        steps = np.linspace(0, 20000, points).astype(int)
        ts = 1_700_000_000_000 + i
        for s in np.linspace(0, 20000, 4 * points).astype(int):
            ms.append(Metric("loss", float(rng.lognormal(-3, 1)), ts, int(s)))
        for s in steps:
            ms.append(Metric("reward", float(rng.normal(0, 1)), ts, int(s)))
            keys = [f"V_s{c}" for c in range(15)] if env == "gridworld" else ["V_O", "V_pT", "V_T"]
            ms += [Metric(k, float(rng.normal(-0.2, 0.1)), ts, int(s)) for k in keys]
        ms += [Metric("robust_reward", float(rng.normal()), ts, j) for j in range(len(ALPHAS))]
        fin = {
            "final_loss": float(rng.lognormal(-5, 2)),
            "threshold": -1 / (1 - gamma),
            "goal_reached": float(rng.integers(2)),
            "regime_bad": float(rng.integers(2)),
        }
        if env == "cartpole":
            fin.update({k: float(rng.normal(0, 10)) for k in ("V_O", "V_pT", "V_T")})
            fin.update(
                probe_pre_terminal_above=float(rng.integers(100)),
                probe_terminal_above=float(rng.integers(100)),
            )
        ms += [Metric(k, v, ts, 20000) for k, v in fin.items()]
        n_points += len(ms)
        plist = [Param(k, str(v)) for k, v in params.items()]
        for a in range(0, len(ms), 1000):
            client.log_batch(
                rid,
                metrics=ms[a : a + 1000],
                params=plist if a == 0 else [],
                tags=[RunTag("tdrg.regime", "good")] if a == 0 else [],
            )
        client.set_terminated(rid, "FINISHED")
        if i and i % 200 == 0:
            print(f"  built {i} runs ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return uri, n_points


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="benchmarks/report_speed.py")
    p.add_argument("--runs", type=int, default=1000)
    p.add_argument("--points", type=int, default=50, help="eval points per history")
    p.add_argument("--store", help="folder of the synthetic store (default: a temp folder)")
    p.add_argument("--keep", action="store_true", help="keep the temp store")
    a = p.parse_args(argv)
    root = Path(a.store or tempfile.mkdtemp(prefix="tdrg-report-bench-"))
    root.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    if (root / "mlflow.db").exists():
        uri, n_points = f"sqlite:///{root / 'mlflow.db'}", -1
        built = 0.0
    else:
        uri, n_points = build(root, a.runs, a.points)
        built = time.perf_counter() - t
    from tdrg.report import query
    from tdrg.report.__main__ import main as report

    t = time.perf_counter()
    s = query.load(uri)
    read = time.perf_counter() - t
    t = time.perf_counter()
    rc = report(["--uri", uri, "--out", str(root / "report")])
    total = time.perf_counter() - t
    print(f"runs {len(s.runs)}  metric points {n_points if n_points >= 0 else '(reused store)'}")
    print(f"store built in {built:.1f} s (not part of the report)")
    print(f"search_runs + bulk metric read  {read:6.1f} s")
    print(f"whole report (read included)   {total:6.1f} s  (target < 60 s for 1000 runs)")
    if not (a.store or a.keep):
        shutil.rmtree(root, ignore_errors=True)
    return rc


if __name__ == "__main__":
    sys.exit(main())
