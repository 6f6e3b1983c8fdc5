"""Grid World's bad share against the training step: how many trials hold a bad policy when.

A trial's policy is bad at an evaluation step when its greedy rollout from the paper's start
cell misses the goal (`success_rate` < 0.5; at the last step this is `goal_reached == 0`). A run
the divergence guard stopped counts as bad from its last point on (the claims' `failed: meet`).
Each step's share k/n carries a 95 % Clopper–Pearson interval; the paper's own counts are
marked where its training ends. The sensitivity study (`+experiment=gridworld_sensitivity`)
reads one share per setting: docs/report.md states the rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats  # noqa: E402

from tdrg.report import groups as groups_mod  # noqa: E402
from tdrg.report.query import Store  # noqa: E402
from tdrg.report.verdicts import method_of  # noqa: E402
from tdrg.tracking.names import TAG_EXPERIMENT, column  # noqa: E402

KEY = "success_rate"
"""The per-step greedy outcome the curve reads (Grid World: 1 if the start reaches the goal)."""
LEVEL = 0.95
PAPER_SHARE_FAR = 0.80
"""The bad share a setting must be told apart from (what quick Grid World RG shows, 7/8)."""


def clopper_pearson(k: int, n: int, level: float = LEVEL) -> tuple[float, float]:
    """The exact (Clopper–Pearson) two-sided interval for a binomial share k/n; (nan, nan)
    for n = 0. Its coverage is at least `level` for every true share."""
    if n <= 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="exact")
    return (float(ci.low), float(ci.high))


def _bad_by_step(store: Store, rid: str, diverged: bool, grid: np.ndarray) -> np.ndarray | None:
    """1.0 where the run's policy is bad at each grid step (its last value carried forward;
    a diverged run is bad after its last point); None without the metric."""
    steps, vals = store.history(rid, KEY)
    if len(steps) == 0:
        return None
    order = np.argsort(steps, kind="stable")
    steps, vals = np.asarray(steps)[order], np.asarray(vals, float)[order]
    idx = np.searchsorted(steps, grid, side="right") - 1
    bad = np.where(idx >= 0, vals[np.clip(idx, 0, None)] < 0.5, np.nan).astype(float)
    if diverged:
        bad[grid > steps[-1]] = 1.0
    return bad


def curve(store: Store, runs: pd.DataFrame) -> pd.DataFrame:
    """Per method and evaluation step: k bad of n trials, the share and its 95 % interval."""
    if runs.empty:
        return pd.DataFrame(columns=["method", "step", "k", "n", "share", "lo", "hi"])
    div = set(runs.loc[groups_mod.diverged(runs), "run_id"])
    grid = np.unique(np.concatenate([store.history(r, KEY)[0] for r in runs["run_id"]]))
    rows = []
    for meth, part in runs.groupby(method_of(runs), sort=True):
        flags = [_bad_by_step(store, r, r in div, grid) for r in part["run_id"]]
        m = np.array([f for f in flags if f is not None])
        if m.size == 0:
            continue
        for j, step in enumerate(grid):
            col = m[:, j][np.isfinite(m[:, j])]
            k, n = int(col.sum()), int(col.size)
            lo, hi = clopper_pearson(k, n)
            rows.append((meth, int(step), k, n, k / n if n else math.nan, lo, hi))
    return pd.DataFrame(rows, columns=["method", "step", "k", "n", "share", "lo", "hi"])


@dataclass(frozen=True)
class Mark:
    """The paper's count for one method (k bad of n trials at its final step)."""

    method: str
    k: int
    n: int
    step: int


def paper_marks(claim_list: list, paper_steps: int) -> list[Mark]:
    """The paper's bad counts on Grid World, read from the claims (never written here):
    a `rate` of `goal_reached == 0` gives k of n; an `all` of `goal_reached == 1` gives 0 of n."""
    out = []
    for c in claim_list:
        if c.experiment != "td_vs_rg_gridworld" or not isinstance(c.paper, dict):
            continue
        if c.kind == "rate" and c.condition.replace(" ", "") == "goal_reached==0":
            out.append(Mark(c.method, int(c.paper["k"]), int(c.paper["n"]), paper_steps))
        elif c.kind == "all" and c.condition.replace(" ", "") == "goal_reached==1":
            n = int(c.paper["n"])
            out.append(Mark(c.method, n - int(c.paper["k"]), n, paper_steps))
    return out


COLORS = {"td": "#1f77b4", "rg": "#d62728"}


def figure(cur: pd.DataFrame, marks: list[Mark], title: str, path: Path) -> str:
    """Draw the share of bad trials per step with its band and the paper's marks; the caption."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for meth, part in cur.groupby("method", sort=True):
        c = COLORS.get(str(meth), "#555")
        n = int(part["n"].max())
        ax.plot(part["step"], part["share"], color=c, lw=1.6, label=f"{meth} (n = {n})")
        ax.fill_between(part["step"], part["lo"], part["hi"], color=c, alpha=0.18, lw=0)
    for m in marks:
        lo, hi = clopper_pearson(m.k, m.n)
        c = COLORS.get(m.method, "#555")
        ax.errorbar(
            [m.step],
            [m.k / m.n],
            yerr=[[m.k / m.n - lo], [hi - m.k / m.n]],
            fmt="D",
            color=c,
            mfc="white",
            capsize=3,
            label=f"paper {m.method}: {m.k}/{m.n}",
        )
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("training step")
    ax.set_ylabel("share of trials with a bad policy")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    last = cur.sort_values("step").groupby("method").tail(1)
    ends = "; ".join(
        f"{r.method} {r.k}/{r.n} bad at step {r.step} [{r.lo:.2f}, {r.hi:.2f}]"
        for r in last.itertuples()
    )
    return (
        "Share of trials whose greedy policy misses the goal, per evaluation step, with 95 % "
        f"Clopper–Pearson bands; diamonds: the paper's counts at its last step. {ends}."
    )


@dataclass(frozen=True)
class Setting:
    """One setting of the sensitivity study: RG's final bad share and what it says."""

    label: str
    k: int
    n: int
    lo: float
    hi: float
    reaches: bool
    """The 95 % interval holds the paper's share and lies below PAPER_SHARE_FAR."""


def final_share(store: Store, runs: pd.DataFrame, method: str = "rg") -> tuple[int, int]:
    """(bad, trials) of `method` at each run's last evaluation step."""
    cur = curve(store, runs[method_of(runs) == method])
    if cur.empty:
        return (0, 0)
    last = cur.sort_values("step").iloc[-1]
    return int(last["k"]), int(last["n"])


def settings(store: Store, grs: list, paper_share: float) -> list[Setting]:
    """Each sensitivity group (runs tagged gridworld_sensitivity) with its RG bad share,
    labelled by what it changes that not every setting changes."""
    mine = []
    for g in grs:
        tags = set(g.runs.get(column(TAG_EXPERIMENT), pd.Series(dtype=str)).dropna())
        k, n = final_share(store, g.runs) if tags == {"gridworld_sensitivity"} else (0, 0)
        if n:
            mine.append((g, k, n))
    # what each changes from the study's own preset (a setting may be judged as another's)
    over = {id(g): _from_study_preset(g) for g, _, _ in mine}
    shared = set.intersection(*(set(over[id(g)].items()) for g, _, _ in mine)) if mine else set()
    out = []
    for g, k, n in mine:
        lo, hi = clopper_pearson(k, n)
        own = [f"{a}={b}" for a, b in over[id(g)].items() if (a, b) not in shared]
        reaches = lo <= paper_share <= hi and hi < PAPER_SHARE_FAR
        out.append(Setting(", ".join(own) or "the quick preset", k, n, lo, hi, reaches))
    return out


def _from_study_preset(g) -> dict[str, str]:
    """The params of sensitivity group `g` that differ from gridworld_sensitivity's own preset
    at its runs' scale (its overrides are against the preset it is judged as, if any)."""
    scale = g.fields.get(groups_mod.SCALE_TAG, g.fields.get("scale", "quick"))
    ref = groups_mod.preset_params("gridworld_sensitivity", scale, "rg")
    if ref is None:
        return dict(g.overrides)
    return groups_mod.differences(groups_mod.number_params(g.runs.iloc[0]), ref)


def sentence(rows: list[Setting], paper: Mark | None) -> str:
    """The study's answer in one sentence: the settings at which RG's bad share is the
    paper's, then those whose interval lies wholly above or below it, or is too wide to tell."""
    if not rows or paper is None:
        return "No sensitivity runs yet: `make gridworld-sensitivity` runs the study."
    p = paper.k / paper.n
    share = f"{paper.k}/{paper.n} = {p:.0%}"

    def named(rs: list[Setting]) -> str:
        return ", ".join(f"{r.label} ({r.k}/{r.n})" for r in rs)

    hit = [r for r in rows if r.reaches]
    sides = [
        ("above it at", [r for r in rows if r.lo > p]),
        ("below it at", [r for r in rows if r.hi < p]),
        ("too few trials to tell at", [r for r in rows if not r.reaches and r.lo <= p <= r.hi]),
    ]
    rest = "; ".join(f"{what}: {named(rs)}" for what, rs in sides if rs)
    if hit:
        head = f"RG's bad share is consistent with the paper's {share} at: {named(hit)}"
    else:
        head = (
            f"At none of the {len(rows)} settings tried is RG's bad share consistent with the "
            f"paper's {share} while below {PAPER_SHARE_FAR:.0%}"
        )
    return f"{head}; {rest}." if rest else f"{head}."


def _paper_steps() -> int:
    got = groups_mod.preset_params("td_vs_rg_gridworld", "paper", "rg") or {}
    return int(got.get("train.steps", 0) or 0)


def _latest(grs: list, experiment: str):
    """The newest first-stage group of `experiment`: of its own runs (tagged with it) if any,
    before groups of other presets' runs judged as it (a sensitivity setting)."""
    mine = [g for g in grs if experiment in g.experiments and g.fields.get("stage") == "first"]

    def own(g) -> bool:
        return experiment in set(g.runs.get(column(TAG_EXPERIMENT), pd.Series(dtype=str)).dropna())

    return max(mine, key=lambda g: (own(g), g.runs["start_time"].max())) if mine else None


def sensitivity_figure(rows: list[Setting], paper: Mark | None, path: Path) -> None:
    """One row per setting: RG's final bad share with its 95 % interval, the paper's share."""
    fig, ax = plt.subplots(figsize=(6.4, 0.5 * len(rows) + 1.6))
    y = np.arange(len(rows))
    for i, r in enumerate(rows):
        ax.errorbar(
            [r.k / r.n],
            [i],
            xerr=[[r.k / r.n - r.lo], [r.hi - r.k / r.n]],
            fmt="o",
            color=COLORS["rg"],
            capsize=3,
        )
    if paper is not None:
        ax.axvline(paper.k / paper.n, color="k", ls="--", lw=1, label=f"paper {paper.k}/{paper.n}")
    ax.axvline(PAPER_SHARE_FAR, color="#999", ls=":", lw=1, label=f"{PAPER_SHARE_FAR:.0%}")
    ax.set_yticks(y, [f"{r.label} ({r.k}/{r.n})" for r in rows], fontsize=8)
    ax.set_xlim(-0.03, 1.03)
    ax.set_xlabel("RG: share of trials with a bad policy at the end (95 % Clopper–Pearson)")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report_figures(store: Store, grs: list, claim_list: list, out: Path) -> list:
    """The bad-share figure of the latest td_vs_rg_gridworld group and the sensitivity
    study's figure, as (name, png, caption) rows beside the paper's figures."""
    marks = paper_marks(claim_list, _paper_steps())
    rg_mark = next((m for m in marks if m.method == "rg"), None)
    figs = []
    g = _latest(grs, "td_vs_rg_gridworld")
    if g is not None:
        cur = curve(store, g.runs)
        if not cur.empty:
            title = f"Grid World: bad policies over training ({groups_mod.short(g.fields['code'])})"
            cap = figure(cur, marks, title, out / "bad_share.png")
            figs.append(("Bad share", "bad_share.png", cap))
    rows = settings(store, grs, rg_mark.k / rg_mark.n if rg_mark else math.nan)
    line = sentence(rows, rg_mark)
    if rows:
        sensitivity_figure(rows, rg_mark, out / "sensitivity.png")
        figs.append(("Sensitivity", "sensitivity.png", line))
    return figs
