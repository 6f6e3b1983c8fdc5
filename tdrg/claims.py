"""The paper's claims as data (`conf/claims.yaml`): load and check them.

The report (a later stage of the data flow) turns each claim into a verdict; this module only
says what a claim is, so that training-side tests and the report read the same file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

CLAIMS_FILE = Path(__file__).resolve().parent / "conf" / "claims.yaml"
KINDS = ("paired", "count", "value", "trend")
DIRECTIONS = {
    "paired": ("greater", "greater_equal", "less"),
    "trend": ("decreasing", "increasing"),
}
FINAL_METRICS = (
    "final_loss",
    "final_reward",
    "V_O",
    "V_pT",
    "V_T",
    "regime_bad",
    "goal_reached",
    "regime_VO_below",
    "regime_VpT_below",
    "regime_VT_below",
    "threshold",
    "probe_pre_terminal_above",
    "probe_terminal_above",
)
"""Quantities that are a run's last logged value of the metric of that name (docs/mlflow.md)."""
QUANTITIES = (
    *FINAL_METRICS,
    # histories, as a trend (late minus early half) or a late mean
    "reward",
    "loss",
    "reward_late",
    "robust_reward",
    # Grid World cell values at the end (from V_s{i} and env.layout)
    "V_nonterminal_mean",
    "V_goal",
    "traps_highest",
    "goal_lowest",
    # continuation runs: the largest loss in the first 10 % of training, the parent's final loss
    "loss_max_early",
    "parent_final_loss",
)
"""Per-run quantities a claim may name (computed by the report from the store)."""


@dataclass(frozen=True)
class Claim:
    """One quantitative claim of the paper (fields as documented in conf/claims.yaml)."""

    id: str
    experiment: str
    figure: str
    text: str
    kind: str
    metric: str = ""
    method: str = ""
    a: str = ""
    b: str = ""
    direction: str = ""
    per: str = ""
    share: float = 1.0
    condition: str = ""
    scale: str = ""
    paper: Any = None
    select: dict[str, str] = field(default_factory=dict)


def load(path: Path = CLAIMS_FILE) -> list[Claim]:
    """Every claim of the file, checked: ValueError names the first bad one."""
    raw = yaml.safe_load(path.read_text())["claims"]
    claims = [Claim(**c) for c in raw]
    ids = [c.id for c in claims]
    if len(set(ids)) != len(ids):
        raise ValueError(f"{path}: claim ids repeat")
    for c in claims:
        check(c)
    return claims


def check(c: Claim) -> None:
    """Raise ValueError if the claim lacks what its kind needs."""

    def need(ok: bool, what: str) -> None:
        if not ok:
            raise ValueError(f"claim {c.id}: {what}")

    need(c.kind in KINDS, f"kind {c.kind!r} is not one of {KINDS}")
    if c.kind in DIRECTIONS:
        need(c.direction in DIRECTIONS[c.kind], f"direction {c.direction!r}")
    if c.kind in ("paired", "value", "trend"):
        need(c.metric in QUANTITIES, f"metric {c.metric!r} is not a known quantity")
    if c.kind == "paired":
        need(bool(c.a and c.b), "a paired claim needs methods a and b")
        need(c.per in ("", "alpha") and 0 < c.share <= 1, "per/share")
    else:
        need(bool(c.method), "needs a method")
    if c.kind == "count":
        need(bool(c.condition), "a count needs a condition")
        need(
            isinstance(c.paper, dict) and 0 <= c.paper.get("k", -1) <= c.paper.get("n", -1),
            "a count's paper value is {k, n} with 0 <= k <= n",
        )
    if c.kind == "value":
        need(isinstance(c.paper, int | float), "a value claim needs the paper's number")
        need(c.scale in ("", "log10"), f"scale {c.scale!r}")
    need(
        set(c.select) <= {"stage"} and c.select.get("stage", "first") in ("first", "second"),
        f"select {c.select!r}",
    )
