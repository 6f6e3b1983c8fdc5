"""The paper's figures F1-F11, the four-env aggregate A1 and the per-group comparison figures
from the store (matplotlib, Agg). Each function draws its PNGs and returns their captions; an
experiment without runs gives a "not run" panel with the command."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.ticker import ScalarFormatter  # noqa: E402

from tdrg.evaluation.figures import draw_map  # noqa: E402
from tdrg.report import aggregate, quantities  # noqa: E402
from tdrg.report.query import Store  # noqa: E402
from tdrg.report.verdicts import command, method_of  # noqa: E402
from tdrg.tracking.names import TAG_INIT_RUN, TAG_SETTING, column  # noqa: E402

COLORS = {
    "td": "#1f77b4",
    "rg": "#d62728",
    "bsg": "#2ca02c",
    "residual": "#9467bd",
    "tdc": "#8c564b",
    "gtd2": "#e377c2",
    "etd": "#17becf",
}
DPI = 90


def color(method: str) -> str:
    return COLORS.get(method, "#7f7f7f")


def _save(fig, path: Path) -> None:
    for ax in fig.axes:
        scalar = isinstance(ax.yaxis.get_major_formatter(), ScalarFormatter)
        if (
            scalar
            and ax.get_yscale() == "linear"
            and ax.get_label() != "<colorbar>"
            and not ax.images
        ):
            ax.ticklabel_format(axis="y", useOffset=False)
            lo, hi = ax.get_ylim()
            if ax.has_data() and abs(hi - lo) < 1e-9 * max(1.0, abs(lo)):
                ax.set_ylim(lo - 1, hi + 1)  # a constant curve: no ±1e-12 ticks
    fig.tight_layout(rect=(0, 0, 1, 0.94) if fig._suptitle is not None else None)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)


def not_run(path: Path, title: str, experiments: list[str]) -> str:
    fig, ax = plt.subplots(figsize=(7, 2.2))
    ax.axis("off")
    cmds = "\n".join(command(e) for e in experiments)
    ax.text(0.5, 0.6, "not run", ha="center", va="center", fontsize=20, color="#999")
    ax.text(0.5, 0.2, cmds, ha="center", va="center", fontsize=9, family="monospace")
    ax.set_title(title)
    _save(fig, path)
    return f"Not run: no finished runs of {', '.join(experiments)}. Produce them with: {cmds}"


def caption(runs: pd.DataFrame, group: str) -> str:
    m = method_of(runs)
    per = ", ".join(f"{k}: {v}" for k, v in m.value_counts().sort_index().items())
    return f"{len(runs)} runs ({per} trials), {group}."


def curves(store: Store, runs: pd.DataFrame, key: str) -> tuple[np.ndarray, np.ndarray]:
    """(steps, values (trials, steps)) of one metric, aligned on the union of steps."""
    hs = [store.history(r, key) for r in runs["run_id"]]
    hs = [(s, quantities.finite(v)) for s, v in hs if len(s)]
    if not hs:
        return np.zeros(0), np.zeros((0, 0))
    steps = np.unique(np.concatenate([s for s, _ in hs]))
    out = np.full((len(hs), len(steps)), np.nan)
    for i, (s, v) in enumerate(hs):
        out[i, np.searchsorted(steps, s)] = v
    return steps, out


def _band(ax, steps, vals, method, log=False, marker=None):
    """Each run as a thin line, their mean, and a seeded bootstrap band of the mean clipped to
    the runs' range (aggregate.mean_band; none at n = 1). On a log axis: over log10 values, so
    the line is the geometric mean."""
    if not len(steps):
        return
    vals = np.asarray(vals, float)
    if log:
        vals = np.where(vals > 0, vals, np.nan)
    n = vals.shape[0]
    col = color(method)
    for v in vals:  # fainter as runs get many, so the mean stays readable
        ax.plot(steps, v, color=col, lw=0.8, alpha=min(0.45, max(0.1, 4 / n)))
    work = np.log10(vals) if log else vals
    mean, lo, hi = aggregate.mean_band(np.where(np.isfinite(work), work, np.nan))
    if log:
        mean, lo, hi = 10**mean, 10**lo, 10**hi
    what = "geometric mean" if log else "mean"
    ax.plot(steps, mean, color=col, lw=2, marker=marker, label=f"{method.upper()} {what} (n={n})")
    if n > 1:
        ax.fill_between(steps, lo, hi, color=col, alpha=0.2, lw=0)
    if log:
        ax.set_yscale("log")


BAND = "thin lines: runs; bold: mean; shaded: 95% bootstrap band of the mean"


def _by_method(runs):
    m = method_of(runs)
    return [(k, runs[m == k]) for k in sorted(m.unique())]


def _span_decades(vals) -> bool:
    v = np.asarray(vals, float)
    v = v[np.isfinite(v) & (v > 0)]
    return v.size > 1 and v.max() / v.min() > 100


def training_panel(ax, store, runs, key, ylabel, log=None):
    for meth, r in _by_method(runs):
        steps, vals = curves(store, r, key)
        use_log = _span_decades(vals) if log is None else log
        _band(ax, steps, vals, meth, log=use_log)
    ax.set_xlabel("training step")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)


# ---------------------------------------------------------------------------------------------


def f1(store, exp_runs, path):
    runs = exp_runs.get("td_vs_rg_gridworld")
    if runs is None:
        return not_run(path, "F1 · Grid World map", ["td_vs_rg_gridworld"])
    runs, group = runs
    lay = quantities.layout(runs.iloc[0])
    fig, ax = plt.subplots(figsize=(5, 3.2))
    draw_map(ax, lay, title="F1 · Grid World map (S start, T trap, G goal)")
    _save(fig, path)
    return f"The map from param env.layout {list(lay.rows)}. {caption(runs, group)}"


ENV_EXPS = ("td_vs_rg_gridworld", "td_vs_rg_cartpole", "td_vs_rg_mountaincar", "td_vs_rg_acrobot")


def _not_run_panel(ax, experiment: str) -> str:
    """One env's panel of a four-env figure when its experiment has no runs; its caption."""
    text = "not run\n" + command(experiment).replace(" +", "\n+")
    ax.text(
        0.5, 0.5, text, ha="center", va="center", fontsize=8, color="#666", transform=ax.transAxes
    )
    ax.set_xticks([])
    ax.set_yticks([])
    return f"{experiment}: not run (`{command(experiment)}`)"


def f2(store, exp_runs, path):
    if not any(e in exp_runs for e in ENV_EXPS):
        return not_run(path, "F2 · reward during training", list(ENV_EXPS))
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.4))
    caps = []
    for ax, e in zip(axes, ENV_EXPS, strict=True):
        ax.set_title(e.replace("td_vs_rg_", ""), fontsize=10)
        if e not in exp_runs:
            caps.append(_not_run_panel(ax, e))
            continue
        runs, group = exp_runs[e]
        training_panel(ax, store, runs, "reward", "accumulated reward", log=False)
        caps.append(f"{e}: {caption(runs, group)}")
    fig.suptitle(f"F2 · accumulated reward of the greedy policy during training ({BAND})")
    _save(fig, path)
    return " ".join(caps)


def f3(store, exp_runs, path):
    if not any(e in exp_runs for e in ENV_EXPS):
        return not_run(path, "F3 · reward vs perturbation α", list(ENV_EXPS))
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.4))
    caps = []
    for ax, e in zip(axes, ENV_EXPS, strict=True):
        ax.set_title(e.replace("td_vs_rg_", ""), fontsize=10)
        if e not in exp_runs:
            caps.append(_not_run_panel(ax, e))
            continue
        runs, group = exp_runs[e]
        al = quantities.alphas(runs.iloc[0])
        for meth, r in _by_method(runs):
            vals = np.array([quantities.robust(store, rid, al) for rid in r["run_id"]])
            _band(ax, np.asarray(al), vals, meth, marker="o")
        if len(al) > 2 and min(a for a in al if a > 0) * 100 < max(al):
            ax.set_xscale("symlog", linthresh=min(a for a in al if a > 0))
        ax.set_xlabel("noise scale α (param eval.alphas)")
        ax.set_ylabel("accumulated reward")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        caps.append(f"{e}: {caption(runs, group)}")
    fig.suptitle(f"F3 · reward of θ + α·ε vs α ({BAND})")
    _save(fig, path)
    return " ".join(caps)


def _state_values(store, rid):
    """The run's tables/state_values.parquet (final step), or None."""
    from mlflow.tracking import MlflowClient

    try:
        local = MlflowClient(store.uri).download_artifacts(rid, "tables/state_values.parquet")
        df = pd.read_parquet(local)
    except Exception:  # noqa: BLE001 - an artifact may be missing; the panel then has no arrows
        return None
    last = df[df["step"] == df["step"].max()].sort_values("state")
    return last


def pick_f4(runs: pd.DataFrame, q: pd.DataFrame):
    """The first seed with RG bad (goal not reached) and TD good, same init_fingerprint."""
    qi = q.set_index("run_id")
    m = method_of(runs)
    td, rg = runs[m == "td"], runs[m == "rg"]
    fallback = None
    for _, r in rg.sort_values("params.seed", key=lambda s: s.astype(int)).iterrows():
        t = td[td["params.init_fingerprint"] == r["params.init_fingerprint"]]
        if t.empty:
            continue
        t = t.iloc[0]
        fallback = fallback or (t, r, "no seed had RG bad and TD good: first matched pair")
        if qi.at[r["run_id"], "goal_reached"] == 0 and qi.at[t["run_id"], "goal_reached"] == 1:
            return t, r, "first seed with RG bad and TD good"
    return fallback


def f4(store, exp_runs, path, q=None):
    e = "td_vs_rg_gridworld"
    if e not in exp_runs:
        return not_run(path, "F4 · Grid World, TD beside RG from one init", [e])
    runs, group = exp_runs[e]
    q = q if q is not None else quantities.per_run(store, runs)
    drawn = f4_pair(store, runs, q, path)
    if drawn is None:
        return not_run(path, "F4 · no TD/RG pair shares an init_fingerprint", [e])
    return f"{drawn} {caption(runs, group)}"


def f4_pair(store, runs, q, path, outcomes=None) -> str | None:
    """F4 from `runs` of the store (`pick_f4`'s pair; q: their goal_reached by run_id), its
    outcome panel over `outcomes` (runs, q) when given (a study's whole table), else over
    `runs`; the caption's first sentence, or None without a matched pair."""
    pick = pick_f4(runs, q)
    if pick is None:
        return None
    t, r, why = pick
    lay = quantities.layout(r)
    fig, axes = plt.subplots(2, 3, figsize=(15, 7))
    pair = ((t, "td"), (r, "rg"))
    for ax, (run, meth) in zip(axes[0, :2], pair, strict=True):
        _f4_map(ax, store, run, meth, lay)
    _f4_loss(axes[0, 2], store, pair)
    for ax, (run, meth) in zip(axes[1, :2], pair, strict=True):
        _f4_dynamics(ax, store, run, meth, lay)
    _f4_outcomes(axes[1, 2], *(outcomes or (runs, q)))
    fig.suptitle(
        f"F4 · Grid World, TD beside RG from one init ({why}; init {r['params.init_fingerprint']})"
    )
    _save(fig, path)
    return f"Pair: seed {r['params.seed']} ({why}, matched by init_fingerprint)."


def _f4_map(ax, store, run, meth: str, lay) -> None:
    """One run's final cell values and greedy policy on the map, with a colorbar."""
    _, vals = quantities.value_history(store, run["run_id"], lay)
    sv = _state_values(store, run["run_id"])
    greedy = sv["greedy"].to_numpy() if sv is not None and len(sv) == vals.shape[1] else None
    values = vals[-1] if len(vals) else None
    title = f"{meth.upper()} seed {run['params.seed']}: final values, greedy policy"
    im = draw_map(ax, lay, values, greedy, title)
    if values is not None:
        plt.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="V = max Q")


def _f4_loss(ax, store, pair) -> None:
    """The pair's loss histories, log scale."""
    for run, meth in pair:
        s, v = store.history(run["run_id"], "loss")
        ax.plot(s, quantities.finite(v), color=color(meth), label=meth.upper())
    ax.set_yscale("log")
    ax.set_xlabel("training step")
    ax.set_ylabel("loss (mean squared Bellman residual)")
    ax.set_title("loss, log scale", fontsize=10)
    ax.legend(fontsize=8)


def _f4_dynamics(ax, store, run, meth: str, lay) -> None:
    """One run's value of each cell over training, terminal cells dashed, the threshold."""
    s, vals = quantities.value_history(store, run["run_id"], lay)
    for i in lay.nonterminal:
        ax.plot(s, vals[:, i], color=color(meth), alpha=0.5, lw=1)
    for i in lay.traps + lay.goals:
        ax.plot(s, vals[:, i], color="k", ls="--", lw=1)
    thr = float(run.get("metrics.threshold", np.nan))
    ax.axhline(thr, color="orange", lw=2, label=f"threshold r_s/(1-γ) = {thr:.3g}")
    ax.set_xlabel("training step")
    ax.set_ylabel("V of each cell")
    ax.set_title(f"{meth.upper()} value dynamics (dashed: terminal cells)", fontsize=10)
    ax.legend(fontsize=8)


def _f4_outcomes(ax, runs: pd.DataFrame, q: pd.DataFrame) -> None:
    """Per method, the trials that reach the goal and those with a bad policy."""
    m = method_of(runs)
    qi = q.set_index("run_id")
    labels, bad, good = [], [], []
    for meth in sorted(m.unique()):
        g = qi.loc[runs.loc[m == meth, "run_id"], "goal_reached"]
        labels.append(meth.upper())
        bad.append(int((g == 0).sum()))
        good.append(int((g == 1).sum()))
    x = np.arange(len(labels))
    ax.bar(x, good, color=[color(lbl.lower()) for lbl in labels])
    ax.bar(x, bad, bottom=good, color="#cccccc", hatch="//")
    for i in x:
        ax.text(i, good[i] + bad[i], f"{bad[i]}/{good[i] + bad[i]} bad", ha="center", va="bottom")
    ax.set_xticks(x, labels)
    ax.set_ylabel("trials")
    ax.set_ylim(0, max([g + b for g, b in zip(good, bad, strict=True)] + [1]) * 1.5)
    ax.set_title("policy outcome over all trials", fontsize=10)
    handles = [  # one swatch per meaning, not the first bar's colour (RG's red beside TD's blue)
        *(Patch(facecolor=color(lbl.lower()), label=f"{lbl}: goal reached") for lbl in labels),
        Patch(facecolor="#cccccc", hatch="//", label="bad policy"),
    ]
    ax.legend(handles=handles, fontsize=8, loc="upper center", ncol=3)  # above the bars


def value_dynamics(store, exp_runs, path, e, title):
    if e not in exp_runs:
        return not_run(path, title, [e])
    runs, group = exp_runs[e]
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.6))
    lay = quantities.layout(runs.iloc[0])
    nonterminal = list(lay.nonterminal)
    for meth, r in _by_method(runs):
        rows = []
        steps = None
        for rid in r["run_id"]:
            s, vals = quantities.value_history(store, rid, lay)
            if len(vals):
                steps = s
                rows.append(vals[:, nonterminal].mean(axis=1)[: len(s)])
        if rows:
            m = min(len(x) for x in rows)
            _band(axes[0], steps[:m], np.array([x[:m] for x in rows]), meth)
    thr = float(runs["metrics.threshold"].iloc[0]) if "metrics.threshold" in runs else np.nan
    axes[0].axhline(thr, color="orange", lw=2, label=f"threshold {thr:.3g}")
    axes[0].set_xlabel("training step")
    axes[0].set_ylabel("mean V over non-terminal cells")
    axes[0].legend(fontsize=8)
    axes[0].set_title("value dynamics", fontsize=10)
    training_panel(axes[1], store, runs, "loss", "loss")
    axes[1].set_title("loss", fontsize=10)
    training_panel(axes[2], store, runs, "reward", "accumulated reward", log=False)
    axes[2].set_title("reward", fontsize=10)
    fig.suptitle(f"{title} ({BAND})")
    _save(fig, path)
    return caption(runs, group)


def f5(store, exp_runs, path):
    return value_dynamics(store, exp_runs, path, "gridworld_gamma085", "F5 · Grid World, γ = 0.85")


def f6(store, exp_runs, path):
    return value_dynamics(store, exp_runs, path, "gridworld_online", "F6 · Grid World, online")


def f7(store, exp_runs, path):
    e = "rg_then_td"
    if e not in exp_runs:
        return not_run(path, "F7 · RG → TD across the switch", [e])
    runs, group = exp_runs[e]
    init = column(TAG_INIT_RUN)
    child = runs[runs.get(init, pd.Series("", index=runs.index)).fillna("") != ""]
    by_id = store.runs.set_index("run_id")
    fig, axes = plt.subplots(1, 2, figsize=(13, 3.8))
    n = 0
    for _, ch in child.iterrows():
        if ch[init] not in by_id.index:
            continue
        n += 1
        _f7_stages(axes, store, ch[init], ch, first=n == 1)
    thr = (
        float(runs["metrics.threshold"].dropna().iloc[0])
        if runs["metrics.threshold"].notna().any()
        else np.nan
    )
    axes[1].axhline(thr, color="orange", lw=2, label=f"threshold {thr:.3g}")
    axes[0].set_yscale("log")
    axes[0].set_xlabel("training step (RG, then TD; dotted: the switch)")
    axes[0].set_ylabel("loss")
    axes[1].set_xlabel("training step (RG, then TD)")
    axes[1].set_ylabel("mean V over non-terminal cells")
    for ax in axes:
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(
        f"F7 · RG → TD: each RG model continued with TD (tdrg.init_run), "
        f"{n} trial{'s' if n != 1 else ''}"
    )
    _save(fig, path)
    trials = f"{n} continued trial{'s' if n != 1 else ''}"
    return f"{trials} (parent run from tag tdrg.init_run). {caption(runs, group)}"


def _f7_stages(axes, store, parent: str, ch: pd.Series, first: bool) -> None:
    """One continued run after its RG parent: loss (left) and mean non-terminal V (right),
    the TD stage shifted to start where the RG stage ends (dotted)."""
    ps, pv = store.history(parent, "loss")
    cs, cv = store.history(ch["run_id"], "loss")
    off = ps[-1] if len(ps) else 0
    rg_label, td_label = ("RG stage", "TD stage") if first else (None, None)
    axes[0].plot(ps, quantities.finite(pv), color=color("rg"), label=rg_label)
    axes[0].plot(cs + off, quantities.finite(cv), color=color("td"), label=td_label)
    axes[0].axvline(off, color="k", ls=":", lw=1)
    lay = quantities.layout(ch)
    if lay is None:
        return
    nonterminal = list(lay.nonterminal)
    s1, v1 = quantities.value_history(store, parent, lay)
    s2, v2 = quantities.value_history(store, ch["run_id"], lay)
    if len(v1):
        axes[1].plot(s1, v1[:, nonterminal].mean(1), color=color("rg"), label=rg_label)
    if len(v2):
        axes[1].plot(s2 + off, v2[:, nonterminal].mean(1), color=color("td"), label=td_label)
    axes[1].axvline(off, color="k", ls=":", lw=1)


def cartpole(store, exp_runs, path, e, title):
    if e not in exp_runs:
        return not_run(path, title, [e])
    runs, group = exp_runs[e]
    fig, axes = plt.subplots(1, 2, figsize=(13, 3.8))
    ax = axes[0]
    sets = ("V_O", "V_pT", "V_T")
    for j, meth_r in enumerate(_by_method(runs)):
        meth, r = meth_r
        for i, key in enumerate(sets):
            v = (
                quantities.finite(r[f"metrics.{key}"].to_numpy(float))
                if f"metrics.{key}" in r
                else []
            )
            x = i + (j - 0.5) * 0.3 + np.linspace(-0.08, 0.08, max(len(v), 1))[: len(v)]
            ax.scatter(
                x,
                v,
                color=color(meth),
                s=18,
                label=f"{meth.upper()} (n={len(r)})" if i == 0 else None,
            )
    thr = (
        float(runs["metrics.threshold"].dropna().iloc[0])
        if runs["metrics.threshold"].notna().any()
        else np.nan
    )
    ax.axhline(thr, color="orange", lw=2, label=f"threshold {thr:.3g}")
    ax.set_xticks(range(3), ["V_O", "V_pT", "V_T"])
    ax.set_ylabel("final mean V over the set")
    ax.set_title("final values per trial", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    training_panel(axes[1], store, runs, "loss", "loss", log=True)
    axes[1].set_title("loss, log scale", fontsize=10)
    fig.suptitle(title)
    _save(fig, path)
    return caption(runs, group)


def f8(store, exp_runs, path):
    return cartpole(
        store,
        exp_runs,
        path,
        "td_vs_rg_cartpole",
        "F8 · Cart Pole: V_O, V_pT, V_T per trial, and loss",
    )


def f9(store, exp_runs, path):
    return cartpole(store, exp_runs, path, "cartpole_gamma08", "F9 · Cart Pole, γ = 0.8")


def f10(store, exp_runs, path):
    return cartpole(store, exp_runs, path, "cartpole_online", "F10 · Cart Pole, online")


def f11(store, exp_runs, path):
    e = "bsg_gridworld"
    if e not in exp_runs:
        return not_run(path, "F11 · backward-semi gradient", [e])
    runs, group = exp_runs[e]
    run = runs.iloc[0]
    lay = quantities.layout(run)
    fig, axes = plt.subplots(1, 2, figsize=(13, 3.8))
    s, vals = quantities.value_history(store, run["run_id"], lay)
    for i in range(vals.shape[1]):
        kind = "trap" if i in lay.traps else "goal" if i in lay.goals else "other"
        col = {"trap": "#d62728", "goal": "#2ca02c", "other": "#999999"}[kind]
        axes[0].plot(s, vals[:, i], color=col, lw=1.5 if kind != "other" else 0.8)
    axes[0].plot([], [], color="#d62728", label="traps")
    axes[0].plot([], [], color="#2ca02c", label="goal")
    axes[0].plot([], [], color="#999999", label="other cells")
    axes[0].set_xlabel("training step")
    axes[0].set_ylabel("V of each cell")
    axes[0].set_title(f"value dynamics, seed {run['params.seed']}", fontsize=10)
    axes[0].legend(fontsize=8)
    training_panel(axes[1], store, runs, "loss", "loss")
    axes[1].set_title("loss", fontsize=10)
    fig.suptitle("F11 · backward-semi gradient on Grid World")
    _save(fig, path)
    return caption(runs, group)


# --- A1: the four envs of the accumulated-reward experiment at once (rliable's panel) ---------


def env_return_range(row: pd.Series) -> tuple[float, float]:
    """The lowest and highest return an evaluation episode of this run can have, from its env's
    rewards and the evaluation horizon (`eval.horizon`, 0: the env's own)."""
    from tdrg.envs.classic import ENVS
    from tdrg.envs.gridworld import GridWorld

    name = row.get("params.env.name")
    if name == "gridworld":
        env = GridWorld(layout=quantities.layout(row) or GridWorld().layout)
        step, ends = env.step_reward, [env.goal_reward, env.trap_reward]
    elif name in ENVS:
        env = ENVS[name]
        step, ends = env.step_reward, [env.terminal_reward]
    else:
        raise ValueError(f"no return range known for env {name!r}")
    try:
        horizon = int(float(row.get("params.eval.horizon", 0) or 0))
    except ValueError:
        horizon = 0
    return aggregate.return_range(step, ends, horizon or env.horizon)


def reward_late(store: Store, run_id: str) -> float:
    """The mean of the late half of a run's `reward` history (the claims' `reward_late`)."""
    return quantities.halves(quantities.finite(store.history(run_id, "reward")[1]))[1]


def a1_scores(store: Store, exp_runs: dict) -> dict:
    """Per env of ENV_EXPS that ran: its return range and each method's normalised scores."""
    out = {}
    for e in ENV_EXPS:
        if e not in exp_runs:
            continue
        runs, group = exp_runs[e]
        lo, hi = env_return_range(runs.iloc[0])
        by = {}
        for meth, r in _by_method(runs):
            raw = np.array([reward_late(store, rid) for rid in r["run_id"]])
            by[meth] = aggregate.normalise(raw[np.isfinite(raw)], lo, hi)
        out[e] = {"range": (lo, hi), "scores": by, "group": group}
    return out


def a1(store, exp_runs, path):
    """Normalised late reward per run and env, IQM per method over the envs with a stratified
    bootstrap interval, and the probability of improvement P(TD > RG)."""
    title = "A1 · all four envs: normalised reward, IQM, probability of improvement"
    if not any(e in exp_runs for e in ENV_EXPS):
        return not_run(path, title, list(ENV_EXPS))
    sc = a1_scores(store, exp_runs)
    ran = [e for e in ENV_EXPS if e in sc]
    methods = sorted({m for e in ran for m in sc[e]["scores"]}, key=lambda m: (m != "td", m))
    fig, axes = plt.subplots(1, 3, figsize=(16, 3.8), gridspec_kw={"width_ratios": [1.6, 1, 1]})
    _a1_runs(axes[0], sc, ran, methods)
    rows = _a1_iqm(axes[1], sc, ran, methods)
    pi_txt = _a1_improvement(axes[2], sc, ran)
    fig.suptitle(title)
    _save(fig, path)
    ranges = "; ".join(f"{e}: [{sc[e]['range'][0]:g}, {sc[e]['range'][1]:g}]" for e in ran)
    missing = [e for e in ENV_EXPS if e not in sc]
    caps = [f"{e}: {caption(exp_runs[e][0], exp_runs[e][1])}" for e in ran]
    return (
        f"Return ranges [R_min, R_max]: {ranges}. IQM: {'; '.join(rows)}. {pi_txt}. "
        f"Bootstrap: percentile, {aggregate.N_RESAMPLES} resamples, seed {aggregate.SEED}. "
        + (f"Not run: {', '.join(missing)}. " if missing else "")
        + " ".join(caps)
    )


def _a1_runs(ax, sc: dict, ran: list[str], methods: list[str]) -> None:
    """Each run's normalised late reward, per env and method."""
    for x, e in enumerate(ENV_EXPS):
        if e not in sc:
            ax.text(x, 0.5, "not run", ha="center", va="center", color="#999", rotation=90)
            continue
        for j, m in enumerate(methods):
            v = sc[e]["scores"].get(m, np.zeros(0))
            off = (j - (len(methods) - 1) / 2) * 0.25
            jit = np.linspace(-0.06, 0.06, max(len(v), 1))[: len(v)]
            ax.scatter(
                x + off + jit,
                v,
                s=16,
                color=color(m),
                alpha=0.8,
                label=m.upper() if e == ran[0] else None,
            )
    labels = [e.replace("td_vs_rg_", "") + ("" if e in sc else "\n(not run)") for e in ENV_EXPS]
    ax.set_xticks(range(len(ENV_EXPS)), labels)
    ax.set_xlim(-0.5, len(ENV_EXPS) - 0.5)
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("normalised late reward\n(R − R_min) / (R_max − R_min)")
    ax.set_title("per run (late-half mean of the reward history)", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)


def _a1_iqm(ax, sc: dict, ran: list[str], methods: list[str]) -> list[str]:
    """Per method the IQM over runs × envs with its interval; the caption's lines."""
    rows = []
    for i, m in enumerate(methods):
        mat = aggregate.score_matrix([sc[e]["scores"].get(m, np.zeros(0)) for e in ran])
        est, (lo, hi) = aggregate.iqm_ci(mat)
        n = int(np.isfinite(mat).sum())
        rows.append(f"{m.upper()} {est:.3f} [{lo:.3f}, {hi:.3f}] (n={n})")
        if np.isfinite(lo):
            ax.barh(i, hi - lo, left=lo, height=0.5, color=color(m), alpha=0.35)
        ax.plot([est, est], [i - 0.3, i + 0.3], color=color(m), lw=3)
        ci = f" [{lo:.2f}, {hi:.2f}]" if np.isfinite(lo) else " (no interval)"
        ax.text(est, i + 0.32, f"{est:.2f}{ci}", ha="center", va="bottom", fontsize=8)
    ax.set_yticks(range(len(methods)), [m.upper() for m in methods])
    ax.set_ylim(-0.6, len(methods) - 0.2)
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel("IQM of normalised reward (runs × envs)")
    ax.set_title("IQM, 95% stratified bootstrap interval", fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    return rows


def _a1_improvement(ax, sc: dict, ran: list[str]) -> str:
    """P(TD > RG) over the envs that ran both, and per env; the caption's sentence."""
    pair = [e for e in ran if {"td", "rg"} <= set(sc[e]["scores"])]
    pi_txt = "P(TD > RG): no env ran both TD and RG"
    if pair:
        x = aggregate.score_matrix([sc[e]["scores"]["td"] for e in pair])
        y = aggregate.score_matrix([sc[e]["scores"]["rg"] for e in pair])
        est, (lo, hi) = aggregate.prob_improvement_ci(x, y)
        if np.isfinite(lo):
            ax.barh(0, hi - lo, left=lo, height=0.5, color=color("td"), alpha=0.35)
        ax.plot([est, est], [-0.3, 0.3], color=color("td"), lw=3, label="over the envs")
        for k, e in enumerate(pair):
            p = aggregate.prob_improvement(x[:, [k]], y[:, [k]])
            yk = 0.45 + 0.15 * k
            ax.plot(p, yk, "D", color="#555", ms=4, label="per env" if k == 0 else None)
            name = f" {e.replace('td_vs_rg_', '')} {p:.2f} "
            ax.text(p, yk, name, ha="left" if p < 0.6 else "right", va="center", fontsize=7)
        pi_txt = f"P(TD > RG) = {est:.3f} [{lo:.3f}, {hi:.3f}] over {', '.join(pair)}"
        ax.legend(fontsize=8, loc="lower left")
    ax.axvline(0.5, color="k", ls=":", lw=1)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.6, 0.6 + 0.15 * max(len(pair), 1))
    ax.set_yticks([0], ["TD vs RG"])
    ax.set_xlabel("P(TD > RG) + ½ P(TD = RG)")
    ax.set_title("probability of improvement, 95% interval", fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    return pi_txt


# --- per-group comparison: any runs of one env/setting/gamma ----------------------------------

SETS = ("V_O", "V_pT", "V_T")


def _logged(store: Store, runs: pd.DataFrame, key: str) -> bool:
    return any(np.isfinite(store.history(r, key)[1]).any() for r in runs["run_id"])


def group_label(runs: pd.DataFrame) -> str:
    """'<env> · <setting> · γ <gamma>' of a group's first run."""
    r = runs.iloc[0]
    parts = [str(r.get("params.env.name", "?")), str(r.get(column(TAG_SETTING), "?"))]
    g = r.get("params.gamma")
    if isinstance(g, str) and g:
        parts.append(f"γ {g}")
    return " · ".join(parts)


def _slug(runs: pd.DataFrame) -> str:
    import hashlib

    ids = ",".join(sorted(runs["run_id"].astype(str)))
    return hashlib.sha256(ids.encode()).hexdigest()[:10]


def outcome_counts(runs: pd.DataFrame) -> pd.DataFrame:
    """Per method: runs by status and, of the FINISHED ones, the final regime and policy."""
    rows = []
    for meth, r in _by_method(runs):
        fin = r[r["status"] == "FINISHED"]

        def n(col, val, fin=fin):
            return int((fin.get(col, pd.Series(np.nan, index=fin.index)) == val).sum())

        rows.append(
            {
                "method": meth,
                "runs": len(r),
                "not finished": int(len(r) - len(fin)),
                "regime good": n("metrics.regime_bad", 0),
                "regime bad": n("metrics.regime_bad", 1),
                "policy succeeds": n("metrics.policy_success", 1),
                "policy fails": n("metrics.policy_success", 0),
            }
        )
    return pd.DataFrame(rows)


def _outcome_panel(ax, runs: pd.DataFrame) -> str:
    oc = outcome_counts(runs)
    cats = [
        ("regime good", "regime bad"),
        ("policy succeeds", "policy fails"),
    ]
    x0 = 0
    ticks, labels = [], []
    for good, bad in cats:
        for k, row in oc.iterrows():
            x = x0 + k
            c = color(row["method"])
            nf = row["not finished"]
            ax.bar(x, row[good], color=c)
            ax.bar(x, row[bad], bottom=row[good], color="#cccccc", hatch="//", edgecolor=c)
            ax.bar(x, nf, bottom=row[good] + row[bad], color="k", alpha=0.6)
            ax.text(
                x, row["runs"], f"{row[good]}/{row['runs']}", ha="center", va="bottom", fontsize=8
            )
            ticks.append(x)
            labels.append(f"{row['method'].upper()}\n{good.split()[0]}")
        x0 += len(oc) + 1
    from matplotlib.patches import Patch

    handles = [
        Patch(color="#888888", label="good / succeeds (method colour)"),
        Patch(facecolor="#cccccc", hatch="//", edgecolor="#666666", label="bad / fails"),
        Patch(color="k", alpha=0.6, label="not finished"),
    ]
    ax.legend(handles=handles, fontsize=7, loc="upper center", ncol=3)
    ax.set_xticks(ticks, labels, fontsize=8)
    ax.set_ylabel("runs")
    ax.set_ylim(0, max(oc["runs"].max(), 1) * 1.45)
    ax.set_title("final outcome per method", fontsize=10)
    return "; ".join(
        f"{r['method'].upper()}: regime good {r['regime good']}, bad {r['regime bad']}, "
        f"policy succeeds {r['policy succeeds']} of {r['runs']} runs"
        + (f" ({r['not finished']} not finished)" if r["not finished"] else "")
        for _, r in oc.iterrows()
    )


def group_figures(
    store: Store, runs: pd.DataFrame, outdir: Path, name: str | None = None
) -> list[tuple[str, str, str]]:
    """The comparison figures of one group of runs (one env, setting, γ; any methods and seeds):
    reward and loss during training, V_O / V_pT / V_T where logged; robustness where logged and
    final outcome counts. Writes PNGs into `outdir`; returns (title, file name relative to
    `outdir`, caption) per figure. `name` is the files' stem (default: a hash of the run ids)."""
    if runs.empty:
        raise ValueError("group_figures needs at least one run")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    stem = name or f"group-{_slug(runs)}"
    label = group_label(runs)
    fin = runs[runs["status"] == "FINISHED"]
    per = ", ".join(f"{k}: {v}" for k, v in method_of(runs).value_counts().sort_index().items())
    cap_runs = f"{len(runs)} runs ({per}), {len(runs) - len(fin)} not finished"
    title, logged = _training_figure(store, fin, label, outdir / f"{stem}-training.png")
    out = [(title, f"{stem}-training.png", f"{logged} over training steps. {cap_runs}.")]
    title, cap = _final_figure(store, runs, fin, label, outdir / f"{stem}-final.png")
    out.append((title, f"{stem}-final.png", cap))
    return out


def _training_figure(store: Store, fin: pd.DataFrame, label: str, path: Path) -> tuple[str, str]:
    """Reward, loss and the logged value sets over training; (title, what is drawn)."""
    sets = [k for k in SETS if _logged(store, fin, k)]
    panels = [("reward", "accumulated reward", False), ("loss", "loss (log scale)", True)]
    panels += [(k, f"{k}: mean V over the set", False) for k in sets]
    ncol = min(3, len(panels))
    nrow = -(-len(panels) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.6 * nrow), squeeze=False)
    axes = axes.ravel()
    for ax in axes[len(panels) :]:
        ax.axis("off")
    thr = pd.to_numeric(fin.get("metrics.threshold", pd.Series(dtype=float)), errors="coerce")
    for ax, (key, ylabel, log) in zip(axes, panels, strict=False):
        if fin.empty or not _logged(store, fin, key):
            ax.text(
                0.5,
                0.5,
                f"no {key} logged",
                ha="center",
                va="center",
                transform=ax.transAxes,
                color="#999",
            )
        else:
            training_panel(ax, store, fin, key, ylabel, log=log)
        if key in SETS and thr.notna().any():
            ax.axhline(
                float(thr.dropna().iloc[0]),
                color="orange",
                lw=1.5,
                label=f"threshold {float(thr.dropna().iloc[0]):.3g}",
            )
            ax.legend(fontsize=7)
        ax.set_title(key, fontsize=10)
    title = f"{label}: during training"
    fig.suptitle(f"{title} ({BAND})")
    _save(fig, path)
    return title, ", ".join(["reward", "loss", *sets])


def _final_figure(
    store: Store, runs: pd.DataFrame, fin: pd.DataFrame, label: str, path: Path
) -> tuple[str, str]:
    """The robustness curve (where logged) and the outcome counts; (title, caption)."""
    has_rob = not fin.empty and _logged(store, fin, "robust_reward")
    fig, axes = plt.subplots(
        1, 2 if has_rob else 1, figsize=(11 if has_rob else 5.5, 3.6), squeeze=False
    )
    axes = axes[0]
    if has_rob:
        _robust_panel(axes[0], store, fin)
    oc_cap = _outcome_panel(axes[-1], runs)
    title = f"{label}: at the end of training"
    fig.suptitle(title)
    _save(fig, path)
    return title, ("Robustness curve and " if has_rob else "") + f"outcomes: {oc_cap}."


def _robust_panel(ax, store: Store, fin: pd.DataFrame) -> None:
    """Accumulated reward of the perturbed weights by noise scale, per method."""
    al = quantities.alphas(fin.iloc[0])
    for meth, r in _by_method(fin):
        vals = np.array([quantities.robust(store, rid, al) for rid in r["run_id"]])
        _band(ax, np.asarray(al, float), vals, meth, marker="o")
    if len(al) > 2 and min(a for a in al if a > 0) * 100 < max(al):
        ax.set_xscale("symlog", linthresh=min(a for a in al if a > 0))
    ax.set_xlabel("noise scale α (param eval.alphas)")
    ax.set_ylabel("accumulated reward of θ + α·ε")
    ax.set_title("robustness", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)


FIGURES = {
    "F1": f1,
    "F2": f2,
    "F3": f3,
    "F4": f4,
    "F5": f5,
    "F6": f6,
    "F7": f7,
    "F8": f8,
    "F9": f9,
    "F10": f10,
    "F11": f11,
    "A1": a1,
}
