"""Paired TD - RG table per setting, from the MLflow store (issue 14's statistic).

    python benchmarks/midscale_search.py [--uri sqlite:///mlruns/mlflow.db] [--env mountaincar]
        [--sweep ID ...] [--last-sweeps N] [--filter "params.train.steps = '4000'"]
        [--seeds 0-9] [--pairs]

Beside the paired table, per setting: TD's median final loss, the TD runs in the paper's good
regime and the RG runs in its bad one (the `tdrg.regime` tag: V_O, V_pT and V_T against the
threshold), which is what a setting must show to make the paper's Cart Pole numbers comparable.

Per run: late mean reward = mean of the `reward` history over the evaluations in the second
half of training (step > train.steps / 2, the final one included). Runs are grouped into
settings by the params in SETTING_KEYS; within a setting, TD and RG of one seed are a pair
(same init: the script checks `init_fingerprint`). Per setting it prints the mean paired
difference d = TD - RG, a bootstrap 95 % CI of mean(d) (scipy.stats.bootstrap on d, percentile
method, 10000 resamples, random_state 0), the pairs favouring TD / RG / tied, a one-sided
Wilcoxon signed-rank p (zeros dropped), and the pairs a one-sided paired test needs at this
effect size for 80 % power at alpha 0.05 (normal approximation n = ((z_.95 + z_.80) sd / mean)^2),
and the cost: median and max seconds per run (train + eval, from the runs' metrics).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from tdrg.config import DEFAULT_STORE_URI
from tdrg.tracking.names import legacy_metric, metric_name

SETTING_KEYS = (
    "env.name",
    "train.hidden",
    "train.steps",
    "train.lr",
    "train.lr_decay",
    "train.lr_decay_every",
    "env.obs_scale",
    "eval.every",
    "eval.episodes",
    "eval.horizon",
)
"""Params that define a setting (everything but method and seed)."""

Z_ALPHA = stats.norm.ppf(0.95)  # one-sided alpha = 0.05
Z_BETA = stats.norm.ppf(0.80)  # power 80 %


@dataclass(frozen=True)
class Row:
    """One setting's paired statistic."""

    setting: str
    seeds: str
    n: int
    td: float
    rg: float
    mean_d: float
    lo: float
    hi: float
    n_td: int
    n_rg: int
    n_tie: int
    p_wilcoxon: float
    n_needed: str
    cost_median: float
    cost_max: float
    td_loss: float
    td_good: int
    rg_bad: int


def late_mean_reward(client: object, run_id: str, steps: int) -> float:
    """Mean `reward` over evaluations at step > steps / 2 (NaN if there are none)."""
    hist = client.get_metric_history(run_id, metric_name("reward"))  # type: ignore[attr-defined]
    vals = [m.value for m in hist if m.step > steps / 2]
    return float(np.mean(vals)) if vals else math.nan


def parse_seeds(spec: str | None) -> set[int] | None:
    """'0-3,7' -> {0, 1, 2, 3, 7}; None -> no filter."""
    if not spec:
        return None
    out: set[int] = set()
    for part in spec.split(","):
        lo, _, hi = part.partition("-")
        out.update(range(int(lo), int(hi or lo) + 1))
    return out


def load_runs(uri: str, env: str | None, sweeps: list[str], last: int, filt: str) -> pd.DataFrame:
    """FINISHED offline TD and RG runs matching the filters, one row each, with `late`."""
    import mlflow
    from mlflow.tracking import MlflowClient

    mlflow.set_tracking_uri(uri)
    client = MlflowClient(uri)
    exps = [
        e.experiment_id for e in client.search_experiments() if not env or e.name == f"tdrg-{env}"
    ]
    if not exps:
        return pd.DataFrame()
    terms = ["attributes.status = 'FINISHED'", "params.`setting.name` = 'offline'"]
    if filt:
        terms.append(filt)
    df = mlflow.search_runs(
        experiment_ids=exps, filter_string=" and ".join(terms), order_by=["start_time DESC"]
    )
    if df.empty:
        return df
    df = df[df["params.method.name"].isin(["td", "rg"])]
    key = "tags.tdrg.sweep"
    if last:
        newest = list(dict.fromkeys(df[key]))[:last]
        df = df[df[key].isin(newest)]
    if sweeps:
        df = df[df[key].isin(sweeps)]
    df = df.rename(  # the logged names (eval/reward, ...) to the report's
        columns=lambda c: f"metrics.{legacy_metric(c[8:])}" if c.startswith("metrics.") else c
    ).copy()
    df["seed"] = df["params.seed"].astype(int)
    df["cost"] = df["metrics.train_seconds"] + df["metrics.eval_seconds"]
    df["late"] = [
        late_mean_reward(client, r, int(s))
        for r, s in zip(df["run_id"], df["params.train.steps"], strict=True)
    ]
    df["setting"] = [
        ", ".join(f"{k.split('.')[-1]}={row[f'params.{k}']}" for k in SETTING_KEYS[1:])
        for _, row in df.iterrows()
    ]
    return df


def needed_pairs(d: np.ndarray) -> str:
    """Pairs for 80 % power of a one-sided paired test at alpha 0.05 (normal approximation)."""
    if len(d) < 2:
        return "n/a (one pair)"
    mean, sd = float(np.mean(d)), float(np.std(d, ddof=1))
    if not mean > 0:
        return "none (mean d <= 0)"
    if sd == 0:
        return "1"
    return str(math.ceil(((Z_ALPHA + Z_BETA) * sd / mean) ** 2))


def paired_rows(df: pd.DataFrame, show_pairs: bool) -> list[Row]:
    """One Row per setting (newest first); pairs with different inits are reported and dropped."""
    rows: list[Row] = []
    for setting, g in df.groupby("setting", sort=False):
        td = g[g["params.method.name"] == "td"].drop_duplicates("seed").set_index("seed")
        rg = g[g["params.method.name"] == "rg"].drop_duplicates("seed").set_index("seed")
        seeds = sorted(set(td.index) & set(rg.index))
        bad = [
            s
            for s in seeds
            if td.at[s, "params.init_fingerprint"] != rg.at[s, "params.init_fingerprint"]
        ]
        if bad:
            print(f"warning: {setting}: seeds {bad} have different inits; dropped", file=sys.stderr)
        seeds = [s for s in seeds if s not in bad]
        if not seeds:
            continue
        a = td.loc[seeds, "late"].to_numpy(float)
        b = rg.loc[seeds, "late"].to_numpy(float)
        d = a - b
        if show_pairs:
            print(f"\n{setting}\n| seed | TD | RG | TD - RG |\n| --- | --- | --- | --- |")
            for s, x, y, z in zip(seeds, a, b, d, strict=True):
                print(f"| {s} | {x:.1f} | {y:.1f} | {z:+.1f} |")
        if len(d) > 1 and np.ptp(d) > 0:
            ci = stats.bootstrap(
                (d,),
                np.mean,
                confidence_level=0.95,
                n_resamples=10000,
                method="percentile",
                random_state=0,
            ).confidence_interval
            lo, hi = float(ci.low), float(ci.high)
        else:
            lo = hi = float(np.mean(d))
        nz = d[d != 0]
        p = float(stats.wilcoxon(nz, alternative="greater").pvalue) if len(nz) else math.nan
        cost = pd.concat([td.loc[seeds, "cost"], rg.loc[seeds, "cost"]])
        rows.append(
            Row(
                setting=str(setting),
                seeds=f"{min(seeds)}-{max(seeds)}"
                if len(seeds) == max(seeds) - min(seeds) + 1
                else ",".join(map(str, seeds)),
                n=len(seeds),
                td=float(np.mean(a)),
                rg=float(np.mean(b)),
                mean_d=float(np.mean(d)),
                lo=lo,
                hi=hi,
                n_td=int(np.sum(d > 0)),
                n_rg=int(np.sum(d < 0)),
                n_tie=int(np.sum(d == 0)),
                p_wilcoxon=p,
                n_needed=needed_pairs(d),
                cost_median=float(cost.median()),
                cost_max=float(cost.max()),
                td_loss=float(td.loc[seeds, "metrics.final_loss"].median()),
                td_good=int((td.loc[seeds, "tags.tdrg.regime"] == "good").sum()),
                rg_bad=int((rg.loc[seeds, "tags.tdrg.regime"] == "bad").sum()),
            )
        )
    return rows


def markdown(rows: list[Row]) -> str:
    head = (
        "| setting | seeds | TD late | RG late | mean TD − RG [95 % CI] | TD / RG / tie "
        "| Wilcoxon p (1-sided) | pairs for 80 % power | s per run (median, max) "
        "| TD final loss (median) | TD good / RG bad |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"| {r.setting} | {r.seeds} | {r.td:.1f} | {r.rg:.1f} "
            f"| {r.mean_d:+.1f} [{r.lo:+.1f}, {r.hi:+.1f}] | {r.n_td} / {r.n_rg} / {r.n_tie} "
            f"| {r.p_wilcoxon:.3g} | {r.n_needed} | {r.cost_median:.0f}, {r.cost_max:.0f} "
            f"| {r.td_loss:.3g} | {r.td_good} / {r.rg_bad} of {r.n} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--uri", default=DEFAULT_STORE_URI, help="MLflow tracking URI")
    p.add_argument("--env", help="only this env's experiment (tdrg-ENV)")
    p.add_argument("--sweep", nargs="*", default=[], help="only runs with these tdrg.sweep tags")
    p.add_argument("--last-sweeps", type=int, default=0, help="only the N newest sweeps")
    p.add_argument("--filter", default="", help="extra MLflow filter string (ANDed)")
    p.add_argument("--seeds", help="only these seeds, e.g. 0-3 or 50-59")
    p.add_argument("--pairs", action="store_true", help="also print each setting's pairs")
    args = p.parse_args(argv)
    df = load_runs(args.uri, args.env, args.sweep, args.last_sweeps, args.filter)
    seeds = parse_seeds(args.seeds)
    if not df.empty and seeds is not None:
        df = df[df["seed"].isin(seeds)]
    if df.empty:
        print("no matching FINISHED offline TD/RG runs")
        return 1
    print(markdown(paired_rows(df, args.pairs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
