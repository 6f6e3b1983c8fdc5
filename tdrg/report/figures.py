"""The paper's figures F1-F11 from the store (matplotlib, Agg). Each function draws one PNG and
returns its caption; an experiment without runs gives a "not run" panel with the command."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from tdrg.report import quantities, stats  # noqa: E402
from tdrg.report.query import Store  # noqa: E402
from tdrg.report.verdicts import command, method_of  # noqa: E402

COLORS = {"td": "#1f77b4", "rg": "#d62728", "bsg": "#2ca02c", "residual": "#9467bd"}
ARROWS = ("↑", "↓", "←", "→")
DPI = 90


def color(method: str) -> str:
    return COLORS.get(method, "#7f7f7f")


def _save(fig, path: Path) -> None:
    for ax in fig.axes:
        if ax.get_yscale() == "linear" and ax.get_label() != "<colorbar>" and not ax.images:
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


def _band(ax, steps, vals, method, log=False):
    if not len(steps):
        return
    if log:
        vals = np.where(vals > 0, vals, np.nan)
    mean, lo, hi = stats.band(vals)
    n = vals.shape[0]
    ax.plot(steps, mean, color=color(method), label=f"{method.upper()} (n={n})")
    if n > 1:
        ax.fill_between(steps, lo, hi, color=color(method), alpha=0.2, lw=0)
    if log:
        ax.set_yscale("log")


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


def draw_map(ax, lay, values=None, greedy=None, title=""):
    flat = "".join(lay)
    h, w = len(lay), len(lay[0])
    grid = np.zeros((h, w))
    if values is not None:
        grid = np.asarray(values, float).reshape(h, w)
        im = ax.imshow(grid, cmap="viridis")
        plt.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="V = max Q")
    else:
        from matplotlib.colors import to_rgb

        colors = {"S": "#9ecae1", "T": "#fc9272", "G": "#a1d99b", ".": "#f7f7f7"}
        ax.imshow(np.array([[to_rgb(colors[c]) for c in row] for row in lay]))
    for i, ch in enumerate(flat):
        r, c = divmod(i, w)
        label = {"S": "S", "T": "T", "G": "G"}.get(ch, "")
        txt = label
        if greedy is not None and ch in ".S":
            txt = f"{label} {ARROWS[int(greedy[i])]}".strip()
        if values is not None:
            txt += f"\n{grid[r, c]:.2f}"
        ax.text(
            c,
            r,
            txt,
            ha="center",
            va="center",
            fontsize=9,
            color="w" if values is not None else "k",
        )
    ax.set_xticks(range(w))
    ax.set_yticks(range(h))
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    ax.set_title(title, fontsize=10)


def f1(store, exp_runs, path):
    runs = exp_runs.get("td_vs_rg_gridworld")
    if runs is None:
        return not_run(path, "F1 · Grid World map", ["td_vs_rg_gridworld"])
    runs, group = runs
    lay = quantities.layout(runs.iloc[0])
    fig, ax = plt.subplots(figsize=(5, 3.2))
    draw_map(ax, lay, title="F1 · Grid World map (S start, T trap, G goal)")
    _save(fig, path)
    return f"The map from param env.layout {list(lay)}. {caption(runs, group)}"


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
    fig.suptitle("F2 · accumulated reward of the greedy policy during training (mean, 95% t-band)")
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
            mean, lo, hi = stats.band(vals)
            ax.plot(al, mean, "o-", color=color(meth), label=f"{meth.upper()} (n={len(vals)})")
            if len(vals) > 1:
                ax.fill_between(al, lo, hi, color=color(meth), alpha=0.2, lw=0)
        if len(al) > 2 and min(a for a in al if a > 0) * 100 < max(al):
            ax.set_xscale("symlog", linthresh=min(a for a in al if a > 0))
        ax.set_xlabel("noise scale α (param eval.alphas)")
        ax.set_ylabel("accumulated reward")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        caps.append(f"{e}: {caption(runs, group)}")
    fig.suptitle("F3 · reward of θ + α·ε vs α (mean over runs, 95% t-band)")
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
    pick = pick_f4(runs, q)
    if pick is None:
        return not_run(path, "F4 · no TD/RG pair shares an init_fingerprint", [e])
    t, r, why = pick
    lay = quantities.layout(r)
    fig, axes = plt.subplots(2, 3, figsize=(15, 7))
    for ax, run, meth in ((axes[0, 0], t, "td"), (axes[0, 1], r, "rg")):
        _, vals = quantities.value_history(store, run["run_id"], lay)
        sv = _state_values(store, run["run_id"])
        greedy = sv["greedy"].to_numpy() if sv is not None and len(sv) == vals.shape[1] else None
        draw_map(
            ax,
            lay,
            vals[-1] if len(vals) else None,
            greedy,
            f"{meth.upper()} seed {run['params.seed']}: final values, greedy policy",
        )
    ax = axes[0, 2]
    for run, meth in ((t, "td"), (r, "rg")):
        s, v = store.history(run["run_id"], "loss")
        ax.plot(s, quantities.finite(v), color=color(meth), label=meth.upper())
    ax.set_yscale("log")
    ax.set_xlabel("training step")
    ax.set_ylabel("loss (mean squared Bellman residual)")
    ax.set_title("loss, log scale", fontsize=10)
    ax.legend(fontsize=8)
    for ax, run, meth in ((axes[1, 0], t, "td"), (axes[1, 1], r, "rg")):
        s, vals = quantities.value_history(store, run["run_id"], lay)
        c = quantities.cells(lay)
        for i in c["nonterminal"]:
            ax.plot(s, vals[:, i], color=color(meth), alpha=0.5, lw=1)
        for i in c["traps"] + c["goals"]:
            ax.plot(s, vals[:, i], color="k", ls="--", lw=1)
        thr = float(run.get("metrics.threshold", np.nan))
        ax.axhline(thr, color="orange", lw=2, label=f"threshold r_s/(1-γ) = {thr:.3g}")
        ax.set_xlabel("training step")
        ax.set_ylabel("V of each cell")
        ax.set_title(f"{meth.upper()} value dynamics (dashed: terminal cells)", fontsize=10)
        ax.legend(fontsize=8)
    ax = axes[1, 2]
    m = method_of(runs)
    qi = q.set_index("run_id")
    labels, bad, good = [], [], []
    for meth in sorted(m.unique()):
        g = qi.loc[runs.loc[m == meth, "run_id"], "goal_reached"]
        labels.append(meth.upper())
        bad.append(int((g == 0).sum()))
        good.append(int((g == 1).sum()))
    x = np.arange(len(labels))
    ax.bar(x, good, color=[color(lbl.lower()) for lbl in labels], label="goal reached")
    ax.bar(x, bad, bottom=good, color="#cccccc", hatch="//", label="bad policy")
    for i in x:
        ax.text(i, good[i] + bad[i], f"{bad[i]}/{good[i] + bad[i]} bad", ha="center", va="bottom")
    ax.set_xticks(x, labels)
    ax.set_ylabel("trials")
    ax.set_ylim(0, max([g + b for g, b in zip(good, bad, strict=True)] + [1]) * 1.35)
    ax.set_title("policy outcome over all trials", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(
        f"F4 · Grid World, TD beside RG from one init ({why}; init {r['params.init_fingerprint']})"
    )
    _save(fig, path)
    seed = r["params.seed"]
    return f"Pair: seed {seed} ({why}, matched by init_fingerprint). {caption(runs, group)}"


def value_dynamics(store, exp_runs, path, e, title):
    if e not in exp_runs:
        return not_run(path, title, [e])
    runs, group = exp_runs[e]
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.6))
    lay = quantities.layout(runs.iloc[0])
    c = quantities.cells(lay)
    for meth, r in _by_method(runs):
        rows = []
        steps = None
        for rid in r["run_id"]:
            s, vals = quantities.value_history(store, rid, lay)
            if len(vals):
                steps = s
                rows.append(vals[:, c["nonterminal"]].mean(axis=1)[: len(s)])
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
    fig.suptitle(title)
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
    child = runs[runs.get("tags.tdrg.init_run", pd.Series("", index=runs.index)).fillna("") != ""]
    by_id = store.runs.set_index("run_id")
    fig, axes = plt.subplots(1, 2, figsize=(13, 3.8))
    n = 0
    for _, ch in child.iterrows():
        parent = ch["tags.tdrg.init_run"]
        if parent not in by_id.index:
            continue
        n += 1
        ps, pv = store.history(parent, "loss")
        cs, cv = store.history(ch["run_id"], "loss")
        off = ps[-1] if len(ps) else 0
        lbl = n == 1
        axes[0].plot(
            ps, quantities.finite(pv), color=color("rg"), label="RG stage" if lbl else None
        )
        axes[0].plot(
            cs + off, quantities.finite(cv), color=color("td"), label="TD stage" if lbl else None
        )
        axes[0].axvline(off, color="k", ls=":", lw=1)
        lay = quantities.layout(ch)
        if lay is not None:
            c = quantities.cells(lay)
            s1, v1 = quantities.value_history(store, parent, lay)
            s2, v2 = quantities.value_history(store, ch["run_id"], lay)
            if len(v1):
                axes[1].plot(
                    s1,
                    v1[:, c["nonterminal"]].mean(1),
                    color=color("rg"),
                    label="RG stage" if lbl else None,
                )
            if len(v2):
                axes[1].plot(
                    s2 + off,
                    v2[:, c["nonterminal"]].mean(1),
                    color=color("td"),
                    label="TD stage" if lbl else None,
                )
            axes[1].axvline(off, color="k", ls=":", lw=1)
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
    c = quantities.cells(lay)
    fig, axes = plt.subplots(1, 2, figsize=(13, 3.8))
    s, vals = quantities.value_history(store, run["run_id"], lay)
    for i in range(vals.shape[1]):
        kind = "trap" if i in c["traps"] else "goal" if i in c["goals"] else "other"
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
}
