"""The report's section "Beyond the paper": one figure per experiment of tdrg.report.beyond,
from the FINISHED runs tagged with it at their latest code version, and the target-network
table. The claims of these experiments are judged in the verdict table like the paper's."""

from __future__ import annotations

import html
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tdrg import catalog  # noqa: E402
from tdrg.catalog import BEYOND_EXPERIMENTS  # noqa: E402
from tdrg.report import figures  # noqa: E402
from tdrg.report.groups import code_of  # noqa: E402
from tdrg.report.query import Store  # noqa: E402
from tdrg.tracking.names import TAG_EXPERIMENT, column  # noqa: E402


def _color(method: str) -> str:
    """The report's method colours, and orange for double-sampling RG."""
    return "#ff7f0e" if method == "rg_ds" else figures.color(method)


def experiment_runs(store: Store, name: str) -> pd.DataFrame:
    """FINISHED runs tagged `tdrg.experiment = name`, of the code version that ran last."""
    r = store.runs
    tag = column(TAG_EXPERIMENT)
    if r.empty or tag not in r:
        return r.iloc[0:0]
    mine = r[(r[tag] == name) & (r["status"] == "FINISHED")]
    if mine.empty:
        return mine
    code = mine.apply(code_of, axis=1)
    latest = code[mine.sort_values("start_time", kind="stable").index[-1]]
    return mine[code == latest]


def preset_runs(store: Store, name: str) -> pd.DataFrame:
    """The runs of preset `name` alone: `experiment_runs`, and where a sweep holds several
    presets (catalog.SWEPT_WITHIN: gridworld_slip at p = 0.1, 0.2, 0.3) only those whose
    params are this preset's where the presets of that sweep differ (env.slip)."""
    parent = next((p for p, kids in catalog.SWEPT_WITHIN.items() if name in kids), None)
    family = parent or (name if name in catalog.SWEPT_WITHIN else None)
    if family is None:
        return experiment_runs(store, name)
    runs = experiment_runs(store, family)
    mine = _defining(name)
    differ = {
        k
        for kid in catalog.SWEPT_WITHIN[family]
        for k, v in _defining(kid).items()
        if _defining(family).get(k) != v
    }
    keep = pd.Series(True, index=runs.index)
    for k in sorted(differ):
        keep &= _param(runs, k) == mine.get(k, "")
    return runs[keep]


def _defining(name: str) -> dict[str, str]:
    """A preset's params at quick scale for its first method ({} if it has none)."""
    p = catalog.preset(name) or {}
    methods = p.get("methods") or [""]
    return catalog.preset_params(name, "quick", methods[0]) or {}


def _param(runs: pd.DataFrame, key: str, default: str = "") -> pd.Series:
    col = f"params.{key}"
    return runs[col].fillna(default).astype(str) if col in runs else pd.Series(default, runs.index)


def _metric(runs: pd.DataFrame, key: str) -> np.ndarray:
    col = f"metrics.{key}"
    return runs[col].to_numpy(float) if col in runs else np.full(len(runs), np.nan)


def _empty(ax, what: str) -> None:
    ax.axis("off")
    ax.text(0.5, 0.5, f"not run: {what}", ha="center", va="center", color="#999")


def _training(ax, store: Store, runs: pd.DataFrame, key: str, label: str, title: str) -> None:
    if runs.empty:
        _empty(ax, title)
        return
    figures.training_panel(ax, store, runs, key, label, log=True)
    ax.set_title(title, fontsize=9)


def _phi_panel(ax, baird: pd.DataFrame, residual: pd.DataFrame) -> None:
    """Final weight growth against phi: TD at 0, the residual sweep, RG at 1."""
    meth = _param(baird, "method.name")
    pts = [(0.0, _metric(baird[meth == "td"], "weight_growth"), "td")]
    phis = _param(residual, "method.phi")
    for phi in sorted(set(phis), key=float):
        pts.append((float(phi), _metric(residual[phis == phi], "weight_growth"), "residual"))
    pts.append((1.0, _metric(baird[meth == "rg"], "weight_growth"), "rg"))
    drawn = False
    for x, ys, m in pts:
        ys = ys[np.isfinite(ys) & (ys > 0)]
        if ys.size:
            ax.scatter(np.full(ys.size, x), ys, color=figures.color(m), s=14, alpha=0.7)
            drawn = True
    if not drawn:
        _empty(ax, "baird, baird_residual")
        return
    ax.set_yscale("log")
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xscale("symlog", linthresh=0.02)
    ax.set_xlim(-0.004, 1.3)
    ax.set_xlabel("φ (0: TD, 1: RG)")
    ax.set_ylabel("final ‖w‖ / initial ‖w‖")
    ax.set_title("residual algorithms: where divergence stops", fontsize=9)
    ax.grid(alpha=0.3)


def baird_figure(store: Store, path: Path) -> str:
    """B1: Baird's star, linear features (weights, loss), the phi sweep, and the MLP."""
    baird = experiment_runs(store, "baird")
    residual = experiment_runs(store, "baird_residual")
    mlp = experiment_runs(store, "baird_mlp")
    fig, ax = plt.subplots(2, 3, figsize=(15, 7.5))
    _training(ax[0, 0], store, baird, "weight_norm", "‖w‖", "linear features: weight norm")
    _training(ax[0, 1], store, baird, "loss", "Bellman loss", "linear features: loss")
    value_error = "RMS value error (Q − Q_true)"
    _training(ax[0, 2], store, baird, "value_error", value_error, "linear features: value error")
    _phi_panel(ax[1, 0], baird, residual)
    _training(ax[1, 1], store, mlp, "weight_norm", "‖θ‖", "MLP 64-64 on one-hot states")
    _training(ax[1, 2], store, mlp, "value_error", value_error, "MLP: value error")
    fig.suptitle("B1 · Baird's star (Baird 1995; Sutton & Barto 2018 §11.2)")
    figures._save(fig, path)
    n = {k: len(v) for k, v in (("baird", baird), ("baird_residual", residual), ("mlp", mlp))}
    return (
        f"Baird's star with the expected update (sgd, 49 equal-weight rows): {n['baird']} runs "
        f"of TD and RG on the classic linear features (top: weight norm, loss and the RMS value "
        f"error over every state and action, the truth being 0, per step, log scale; "
        f"{figures.BAND}): a loss that falls is not a value error that falls; bottom left: each "
        f"run's final weight norm over its initial one against φ ({n['baird_residual']} "
        "residual runs between TD at 0 and RG at 1; the dotted line is no growth); bottom "
        f"middle and right: the MLP on one-hot states ({n['mlp']} runs, no claim), its weight "
        "norm and value error."
    )


def _period_panel(ax, store: Store, runs: pd.DataFrame, key: str, label: str, title: str) -> None:
    """baird_target: `key` over training per period C (the geometric mean of its runs)."""
    if runs.empty:
        _empty(ax, "baird_target")
        return
    periods = _param(runs, "method.target_period", "0")
    cmap = plt.get_cmap("viridis")
    order = sorted(set(periods), key=int)
    for i, c in enumerate(order):
        steps, vals = figures.curves(store, runs[periods == c], key)
        vals = np.where(vals > 0, vals, np.nan)
        if not len(steps):
            continue
        with np.errstate(all="ignore"):
            mean = 10 ** np.nanmean(np.log10(vals), axis=0)
        col = cmap(i / max(1, len(order) - 1))
        ax.plot(steps, mean, color=col, lw=2, label=f"TD, C = {c} (n={vals.shape[0]})")
    ax.set_yscale("log")
    ax.set_xlabel("training step")
    ax.set_ylabel(f"{label} (geometric mean)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)


def gradient_td_figure(store: Store, path: Path) -> str:
    """B5: gradient-TD and emphatic TD on the star (√PBE, √VE, ‖w‖), and TD with a target
    network against its period."""
    gtd = experiment_runs(store, "baird_gradient_td")
    etd = experiment_runs(store, "baird_emphatic")
    both = pd.concat([gtd, etd]) if not (gtd.empty and etd.empty) else gtd
    target = experiment_runs(store, "baird_target")
    fig, ax = plt.subplots(2, 3, figsize=(15, 7.5))
    _training(ax[0, 0], store, both, "pbe", "√PBE", "√PBE: what gradient-TD descends")
    _training(ax[0, 1], store, both, "value_error", "√VE (Q − Q_true, RMS)", "√VE")
    _training(ax[0, 2], store, both, "weight_norm", "‖w‖", "weight norm")
    norm_title = "TD with a target network refreshed every C steps"
    _period_panel(ax[1, 0], store, target, "weight_norm", "‖w‖", norm_title)
    _period_panel(ax[1, 1], store, target, "loss", "Bellman loss", "its loss, per C")
    growth = _metric(target, "weight_growth")
    periods = _param(target, "method.target_period", "0")
    if target.empty:
        _empty(ax[1, 2], "baird_target")
    else:
        x = periods.astype(int).to_numpy()
        ok = np.isfinite(growth) & (growth > 0)
        ax[1, 2].scatter(x[ok], growth[ok], color=figures.color("td"), s=14, alpha=0.7)
        ax[1, 2].set_xscale("log")
        ax[1, 2].set_yscale("log")
        ax[1, 2].axhline(1.0, color="k", lw=0.8, ls=":")
        ax[1, 2].set_xlabel("target period C (steps)")
        ax[1, 2].set_ylabel("final ‖w‖ / initial ‖w‖")
        ax[1, 2].set_title("where a target stops divergence", fontsize=9)
        ax[1, 2].grid(alpha=0.3)
    fig.suptitle("B5 · Gradient-TD, emphatic TD and target networks on Baird's star")
    figures._save(fig, path)
    return (
        f"Top: expected TDC and GTD2 ({len(gtd)} runs, the book's α = 0.005 and β = 0.05) and "
        f"expected emphatic TD ({len(etd)} runs, α = 0.03) over the book's 1000 sweeps from "
        "seeded initial weights: √PBE (the projected Bellman error under the behaviour's "
        "distribution), the RMS value error against the true values (all 0) and the weight "
        f"norm, per step, log scale ({figures.BAND}); Sutton & Barto's Figures 11.5 and 11.6 "
        f"show TDC's √PBE falling to 0 while √VE stays near 2, and emphatic TD converging. "
        f"Bottom: semi-gradient TD with a target network refreshed every C steps "
        f"({len(target)} runs over C = 10, 100, 300, 1000 at lr 0.1, 10000 steps): the weight "
        "norm per C, the loss, and each run's final weight norm over its initial one against C "
        "(the dotted line is no growth)."
    )


def target_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per env, method and target period C: runs, geometric-mean final loss, mean final reward,
    and the policy outcomes (Grid World: goal reached; every env: the bad regime)."""
    if runs.empty:
        return pd.DataFrame()
    df = pd.DataFrame(
        {
            "env": _param(runs, "env.name"),
            "method": _param(runs, "method.name"),
            "C": _param(runs, "method.target_period", "0").astype(int),
            "loss": _metric(runs, "final_loss"),
            "reward": _metric(runs, "final_reward"),
            "bad": _metric(runs, "regime_bad"),
            "goal": _metric(runs, "goal_reached"),
        }
    )
    rows = []
    for (env, meth, c), g in df.groupby(["env", "method", "C"], sort=True):
        loss = g["loss"][g["loss"] > 0]
        rows.append(
            {
                "env": env,
                "method": meth,
                "C": c,
                "runs": len(g),
                "final loss (geo. mean)": 10 ** np.log10(loss).mean() if len(loss) else math.nan,
                "final reward (mean)": g["reward"].mean(),
                "bad regime": f"{int(np.nansum(g['bad']))}/{len(g)}",
                "goal reached": f"{int(np.nansum(g['goal']))}/{len(g)}"
                if g["goal"].notna().any()
                else "—",
            }
        )
    return pd.DataFrame(rows)


def target_figure(store: Store, path: Path) -> tuple[str, pd.DataFrame]:
    """B2: final reward and loss per (method, C), one column per env."""
    runs = experiment_runs(store, "target_network")
    table = target_table(runs)
    envs = sorted(set(table["env"])) if len(table) else ["gridworld", "cartpole"]
    fig, ax = plt.subplots(2, len(envs), figsize=(5.5 * len(envs), 7), squeeze=False)
    for j, env in enumerate(envs):
        mine = runs[_param(runs, "env.name") == env]
        if mine.empty:
            _empty(ax[0, j], f"target_network {env}")
            _empty(ax[1, j], f"target_network {env}")
            continue
        _outcome_panel(ax[0, j], mine, "final_reward", "final reward", env, log=False)
        _outcome_panel(ax[1, j], mine, "final_loss", "final loss", env, log=True)
    fig.suptitle("B2 · target networks: TD and RG with the bootstrap from a copy every C steps")
    figures._save(fig, path)
    cap = (
        f"{len(runs)} runs of `target_network`: each dot one run's final reward (top) and final "
        "loss (bottom, log) per method and target period C (0: no target network, the paper's "
        "methods). Exploratory, no claim; the table below gives the counts."
    )
    return cap, table


def _outcome_panel(ax, runs: pd.DataFrame, key: str, label: str, env: str, log: bool) -> None:
    meth, c = _param(runs, "method.name"), _param(runs, "method.target_period", "0").astype(int)
    ticks = []
    for i, (m, period) in enumerate(sorted(set(zip(meth, c, strict=True)))):
        ys = _metric(runs[(meth == m) & (c == period)], key)
        ax.scatter(np.full(ys.size, i), ys, color=figures.color(m), s=16, alpha=0.8)
        ticks.append(f"{m.upper()}\nC={period}")
    ax.set_xticks(range(len(ticks)), ticks, fontsize=8)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(label)
    ax.set_title(env, fontsize=9)
    ax.grid(alpha=0.3)


SLIP_EXPERIMENTS = ("gridworld_slip", "gridworld_slip_p02", "gridworld_slip_p03")


def slip_figure(store: Store, path: Path) -> str:
    """B3: distance to V* and greedy success under slip, per method, against p."""
    parts = [experiment_runs(store, e) for e in SLIP_EXPERIMENTS]
    runs = pd.concat([r for r in parts if not r.empty]) if any(len(r) for r in parts) else parts[0]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    if runs.empty:
        _empty(ax[0], "gridworld_slip")
        _empty(ax[1], "gridworld_slip")
    else:
        runs = runs.drop_duplicates("run_id")
        _slip_panel(ax[0], runs, "vstar_distance_mdp", "max |V − V*| (non-terminal cells)")
        _slip_panel(ax[1], runs, "slip_success_rate", "greedy success, 1000 episodes")
        p = _param(runs, "env.slip").astype(float)
        best = runs.assign(p=p).groupby("p")["metrics.slip_success_optimal"].mean()
        ax[1].plot(best.index, best.values, "k--", lw=1, label="optimal policy")
        ax[1].legend(fontsize=8)
    fig.suptitle("B3 · Grid World with slip p: single-sample RG, double-sampling RG, TD")
    figures._save(fig, path)
    return (
        f"{len(runs)} runs of gridworld_slip: each dot one run (offset per method), the line "
        "the mean per p. Left: the largest distance of V = max Q to the true V* (value "
        "iteration on the known model) over the non-terminal cells; right: the greedy policy's "
        "success over 1000 stochastic episodes from the start, the dashed line the optimal "
        "policy's."
    )


def _slip_panel(ax, runs: pd.DataFrame, key: str, label: str) -> None:
    meth, p = _param(runs, "method.name"), _param(runs, "env.slip").astype(float)
    for i, m in enumerate(sorted(set(meth))):
        mine = runs[meth == m]
        xs, ys = p[meth == m].to_numpy() + 0.006 * (i - 1), _metric(mine, key)
        ax.scatter(xs, ys, color=_color(m), s=12, alpha=0.6)
        means = pd.Series(ys, index=p[meth == m].to_numpy()).groupby(level=0).mean()
        ax.plot(means.index, means.values, color=_color(m), lw=2, label=m.upper())
    ax.set_xlabel("slip p")
    ax.set_ylabel(label)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)


BELLMAN_EXPERIMENTS = ("td_vs_rg_gridworld", *SLIP_EXPERIMENTS)


def bellman_figure(store: Store, path: Path) -> str:
    """B4: final Bellman loss against the value error (max |V − V*|), every run of each Grid
    World experiment, with Spearman's rho (Fujimoto et al. 2022)."""
    from scipy.stats import spearmanr

    fig, ax = plt.subplots(1, len(BELLMAN_EXPERIMENTS), figsize=(4 * len(BELLMAN_EXPERIMENTS), 3.6))
    shown = 0
    for a, name in zip(ax, BELLMAN_EXPERIMENTS, strict=True):
        runs = preset_runs(store, name)
        loss, err = _metric(runs, "final_loss"), _metric(runs, "vstar_distance_mdp")
        ok = np.isfinite(loss) & np.isfinite(err) & (loss > 0)
        if not ok.any():
            _empty(a, name)
            continue
        shown += int(ok.sum())
        meth = _param(runs, "method.name").to_numpy()
        for m in sorted(set(meth[ok])):
            k = ok & (meth == m)
            a.scatter(loss[k], err[k], color=_color(m), s=14, alpha=0.7, label=m.upper())
        rho = spearmanr(np.log10(loss[ok]), err[ok]).statistic if ok.sum() >= 3 else math.nan
        a.set_xscale("log")
        a.set_xlabel("final Bellman loss")
        a.set_ylabel("max |V − V*| (non-terminal cells)")
        a.set_title(f"{name} (rho = {rho:.2f}, n = {int(ok.sum())})", fontsize=9)
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    fig.suptitle("B4 · Bellman error against value error (Fujimoto et al. 2022)")
    figures._save(fig, path)
    return (
        f"{shown} Grid World runs: each dot one run's final loss (log scale) and the largest "
        "distance of its V = max Q to the true V* over the non-terminal cells; rho is "
        "Spearman's over every run of the panel. A loss that told the value error would put "
        "the dots on a rising line (rho > 0); the claims loss_not_value_error_* judge it."
    )


def _table_html(table: pd.DataFrame) -> str:
    if table.empty:
        return "<p class='meta'>target_network: not run.</p>"
    fmt = {"final loss (geo. mean)": "{:.3g}".format, "final reward (mean)": "{:.3f}".format}
    return table.to_html(index=False, formatters=fmt, border=0, classes="beyond")


def section(store: Store, out: Path) -> str:
    """Draw the section's figures into `out`; its HTML (appended to index.html)."""
    e = html.escape
    parts = [
        "<h2 id='beyond'>Beyond the paper</h2>",
        "<p class='meta'>The textbook counterpoints the paper leaves out (experiments "
        f"{', '.join(BEYOND_EXPERIMENTS)}; docs/experiments.md). Their claims are judged above "
        "with the paper's rules; the figures draw the FINISHED runs tagged with each "
        "experiment, at the code version that ran last.</p>",
    ]
    cap = baird_figure(store, out / "B1.png")
    parts.append(
        f"<figure id='B1'><img src='B1.png' alt='B1'><figcaption><b>B1.</b> {e(cap)}"
        "</figcaption></figure>"
    )
    cap, table = target_figure(store, out / "B2.png")
    parts.append(
        f"<figure id='B2'><img src='B2.png' alt='B2'><figcaption><b>B2.</b> {e(cap)}"
        "</figcaption></figure>"
    )
    parts.append(_table_html(table))
    cap = slip_figure(store, out / "B3.png")
    parts.append(
        f"<figure id='B3'><img src='B3.png' alt='B3'><figcaption><b>B3.</b> {e(cap)}"
        "</figcaption></figure>"
    )
    cap = bellman_figure(store, out / "B4.png")
    parts.append(
        f"<figure id='B4'><img src='B4.png' alt='B4'><figcaption><b>B4.</b> {e(cap)}"
        "</figcaption></figure>"
    )
    cap = gradient_td_figure(store, out / "B5.png")
    parts.append(
        f"<figure id='B5'><img src='B5.png' alt='B5'><figcaption><b>B5.</b> {e(cap)}"
        "</figcaption></figure>"
    )
    return "\n".join(parts)


def with_section(page: str, store: Store, out: Path) -> str:
    """`page` (index.html) with the section inserted before its closing tags."""
    head, sep, tail = page.rpartition("</body>")
    return f"{head}{section(store, out)}\n{sep}{tail}" if sep else page + section(store, out)
