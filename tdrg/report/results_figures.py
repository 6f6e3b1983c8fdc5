"""`python -m tdrg.report.results_figures docs/results/NAME`: a study's figures from its
committed table alone, for a study whose store is gone (or was never at hand).

`runs.csv` keeps each run's greedy reward at every evaluation (`eval_reward`) and under noise,
so three figures need nothing else: the reward during training per method (F2's panel: runs,
mean and a 95 % bootstrap band, as the report draws it), the reward under parameter noise at
each α > 0 (F3's panel, from the `robust_at_<j>` columns) and, on the deterministic Grid World,
the share of trials with a bad policy at each step (bad_share.py's curve, Clopper–Pearson
bands, the paper's counts). The greedy outcome there is read from the reward: with the paper's
rewards (−0.01 a move, +1 the goal, −1 a trap, 100 moves at most) a rollout reaches the goal if
and only if its reward is above 0 (the shortest path pays 0.95, a miss at most −1), so
`success_rate` is `reward > 0`. Only the counted runs of the study's groups are drawn.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tdrg import catalog  # noqa: E402
from tdrg.report import bad_share, claims, quantities, query, rejudge  # noqa: E402
from tdrg.report import figures as figs  # noqa: E402
from tdrg.report.export import IDENTITY  # noqa: E402
from tdrg.report.query import ReportError, Store, or_line  # noqa: E402
from tdrg.tracking.names import TAG_METHOD, column  # noqa: E402

GRID_REWARDS = {"env.name": "gridworld", "env.slip": 0.0}
"""A preset whose greedy outcome its reward tells: the deterministic Grid World."""


def history(text: object) -> tuple[np.ndarray, np.ndarray]:
    """'0:-1 500:0.95' -> (steps, values)."""
    pairs = [p.split(":") for p in str(text).split()] if isinstance(text, str) else []
    steps = np.array([int(s) for s, _ in pairs], dtype=np.int64)
    return steps, np.array([float(v) for _, v in pairs], dtype=float)


def outcome_from_reward(experiment: str, scale: str) -> bool:
    """Whether a run's reward tells its greedy outcome (the deterministic Grid World)."""
    p = catalog.preset(experiment) or {}
    params = next(iter(p.get("params", {}).get(scale, {}).values()), {})
    return params.get("env.name") == GRID_REWARDS["env.name"] and float(
        params.get("env.slip", 0.0)
    ) == float(GRID_REWARDS["env.slip"])


def table_store(table: pd.DataFrame, with_outcome: bool) -> tuple[Store, pd.DataFrame]:
    """A Store over the table's counted runs: each run's `reward` history and, where the
    reward tells it, its `success_rate` (reward > 0); the runs in the store's column names."""
    runs = table[table["counted"] == 1].rename(columns={v: k for k, v in IDENTITY.items()})
    runs = runs.reset_index(drop=True)
    runs[column(TAG_METHOD)] = runs["params.method.name"]
    hist = {}
    for rid, text in zip(runs["run_id"], runs["eval_reward"], strict=True):
        steps, rewards = history(text)
        hist[rid] = {"reward": (steps, rewards)}
        if with_outcome:
            hist[rid][bad_share.KEY] = (steps, (rewards > 0).astype(float))
    return Store(uri="", runs=runs, histories=hist), runs


def alphas(experiment: str, scale: str) -> list[float]:
    """The preset's noise scales at `scale` (`eval.alphas`), [] if it has none."""
    p = catalog.preset(experiment) or {}
    params = next(iter(p.get("params", {}).get(scale, {}).values()), {})
    text = params.get("eval.alphas", "[]")
    return [float(a) for a in text.strip("[]").split(",") if a.strip()]


def robustness(runs: pd.DataFrame, table: pd.DataFrame, al: list[float], what: str, path: Path):
    """F3's panel: the reward of θ + α·ε at each α > 0 (`robust_at_<j>`) per method, runs and
    mean with its 95 % bootstrap band, α on a log axis; the caption, or "" without the columns."""
    cols = [f"{quantities.NOISY}{j}" for j in range(1, len(al))]
    if len(al) < 2 or not set(cols) <= set(table.columns):
        return ""
    q = table.set_index("run_id").loc[runs["run_id"], cols].to_numpy(float)
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    meth = runs["params.method.name"].to_numpy()
    for m in sorted(set(meth)):
        figs._band(ax, np.array(al[1:]), q[meth == m], m)
    ax.set(xscale="log", xlabel="noise scale α (θ + α·ε, ε ~ N(0, I))", ylabel="accumulated reward")
    ax.set_title(f"Reward under parameter noise at the end of training\n{what}", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    figs._save(fig, path)
    return f"{figs.BAND}; α > 0 only, {len(cols)} scales from {al[1]:g} to {al[-1]:g}."


def of_experiment(table: pd.DataFrame, experiment: str) -> pd.Series:
    """The table's rows whose group was judged as `experiment` (`experiments`: ';'-joined)."""
    return table["experiments"].fillna("").map(lambda x: experiment in str(x).split(";"))


F4_EXPERIMENT = "td_vs_rg_gridworld"
"""The preset whose one-init panels (F4: values, policy, loss, value dynamics) need a store."""
STORE_FIGURES = {"gridworld_gamma085": "F5", "gridworld_online": "F6", "rg_then_td": "F7"}
STORE_FIGURES["bsg_gridworld"] = "F11"
"""The other presets whose paper figure needs histories the table lacks (values of each cell,
loss), drawn by the report's own figure function over the table's runs that a store holds."""


def _held(uri: str, table: pd.DataFrame, experiment: str) -> tuple[pd.DataFrame, Store]:
    """The table's counted runs of `experiment` and the store's runs among them."""
    mine = table[(table["counted"] == 1) & of_experiment(table, experiment)]
    store = query.load(uri, [experiment])
    return mine, store


def f4_from_store(uri: str, plan: dict, table: pd.DataFrame, path: Path) -> str | None:
    """F4 for the study's `td_vs_rg_gridworld`: its pair from the runs of the table that the
    store at `uri` still holds (value and loss histories are not in the table), its outcome
    panel over every counted run of the table; the caption, or None without a pair there."""
    mine, store = _held(uri, table, F4_EXPERIMENT)
    held = store.runs[store.runs["run_id"].isin(set(mine["run_id"]))]
    if held.empty:
        return None
    q = mine[["run_id", "goal_reached"]].reset_index(drop=True)
    everyone = mine.rename(columns={v: k for k, v in IDENTITY.items()})
    everyone[column(TAG_METHOD)] = everyone["params.method.name"]
    got = figs.f4_pair(store, held, q, path, (everyone, q))
    if got is None:
        return None
    return (
        f"{got} {len(held)} of the table's {len(mine)} runs are in the store ({uri}); the "
        f"outcome panel counts all {len(mine)} from the table. Study {plan['study']}, "
        f"{plan['scale']} scale."
    )


def figure_from_store(
    uri: str, plan: dict, table: pd.DataFrame, experiment: str, path: Path
) -> str | None:
    """The report's figure of `experiment` (STORE_FIGURES) over the table's counted runs that
    the store at `uri` holds (a continuation's first stage too: F7 reads its parent); the
    caption, or None where the store holds none of them."""
    mine, store = _held(uri, table, experiment)
    ids = set(mine["run_id"])
    held = store.runs[store.runs["run_id"].isin(ids)].reset_index(drop=True)
    if held.empty:
        return None
    what = f"study {plan['study']}, {plan['scale']} scale"
    draw_one = figs.FIGURES[STORE_FIGURES[experiment]]
    got = draw_one(store, {experiment: (held, what)}, path)
    return f"{got} {len(held)} of the table's {len(mine)} runs are in the store ({uri})."


def draw(folder: Path, uri: str | None = None) -> list[tuple[str, str]]:
    """Draw the study's figures into `folder`; (file, caption) for each. With `uri`, a store
    holding some of its runs, F4, F5, F6, F7 and F11 too (where their presets ran)."""
    plan, table, _ = rejudge.read(folder)
    experiments = [e["experiment"] for e in plan["experiments"]]
    out = []
    for e in experiments:
        mine = table[of_experiment(table, e)]
        grid = outcome_from_reward(e, plan["scale"])
        store, runs = table_store(mine, grid)
        if runs.empty:
            continue
        what = f"{e} · {plan['scale']} scale · study {plan['study']}"
        fig, ax = plt.subplots(figsize=(6.4, 3.8))
        figs.training_panel(ax, store, runs, "reward", "accumulated reward", log=False)
        ax.set_title(f"Reward of the greedy policy during training\n{what}", fontsize=10)
        name = f"{e}_reward.png"
        figs._save(fig, folder / name)
        out.append((name, f"{figs.BAND}. {figs.caption(runs, what)}"))
        name = f"{e}_robustness.png"
        cap = robustness(runs, mine, alphas(e, plan["scale"]), what, folder / name)
        if cap:
            out.append((name, cap))
        if grid:
            cur = bad_share.curve(store, runs)
            judged = [claims.from_plan(r) for r in plan["claims"]]
            marks = bad_share.paper_marks(judged, int(cur["step"].max()))
            name = f"{e}_bad_share.png"
            title = f"Bad policies over training\n{what}"
            out.append((name, bad_share.figure(cur, marks, title, folder / name)))
    if uri and F4_EXPERIMENT in experiments:
        cap = f4_from_store(uri, plan, table, folder / f"{F4_EXPERIMENT}_F4.png")
        if cap:
            out.append((f"{F4_EXPERIMENT}_F4.png", cap))
    for e in [e for e in experiments if uri and e in STORE_FIGURES]:
        name = f"{e}_{STORE_FIGURES[e]}.png"
        cap = figure_from_store(uri, plan, table, e, folder / name)  # type: ignore[arg-type]
        if cap:
            out.append((name, cap))
    if not out:
        raise ReportError(f"{folder}: no counted runs of {', '.join(experiments)} to draw")
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tdrg.report.results_figures", description=__doc__)
    p.add_argument("folder", type=Path, help="an exported study (docs/results/NAME)")
    p.add_argument(
        "--store",
        metavar="URI",
        help="a tracking store holding some of the study's runs: F4 (one init's values, "
        "policy, loss and value dynamics) from its first qualifying pair, and F5, F6, F7, F11 "
        "(value dynamics, loss) over the runs it holds",
    )
    a = p.parse_args(argv)
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")  # a list of captions
    drawn = or_line("tdrg.report.results_figures", draw, a.folder, a.store)
    if drawn is None:
        return 1
    for name, cap in drawn:
        print(f"{a.folder / name}: {cap}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
