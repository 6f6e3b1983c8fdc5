"""The paper's claims as data (`conf/claims.yaml`): load and check them.

This module says what a claim is; verdicts.py judges one. A bad file (YAML syntax, an unknown
kind or field, a field its kind lacks) is a `ClaimsError` with one line naming the claim.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from tdrg.config import SCALES

CLAIMS_FILE = Path(__file__).resolve().parent.parent / "conf" / "claims.yaml"
KINDS = (
    "value",
    "paired",
    "joint",
    "per_alpha",
    "association",
    "mcnemar",
    "rate",
    "all",
    "typical",
    "trend",
    "conjunction",
)
"""value: "about X" (equivalence); paired: A vs B on shared inits; joint: every one of several
per-pair events at once (RG's loss lower *and* its policy worse), counted over pairs;
per_alpha: A above B at almost all noise scales alpha > 0, pair by pair, counted over pairs by
the `rule` all or typical; association: a rank correlation within a group; mcnemar: a binary outcome
more frequent under A than B on shared inits; rate: k of n against the paper's k of n; all:
every run meets the condition (the paper's all-or-none counts); typical: the paper's one
example, as "most runs show it"; trend: a change over training; conjunction: every claim `of`."""
DIRECTIONS = {
    "paired": ("greater", "greater_equal", "less"),
    "trend": ("decreasing", "increasing"),
    "association": ("greater", "less"),
}
EVENT_DIRECTIONS = ("greater", "less")
"""A joint claim's event: `a`'s metric greater (less) than `b`'s on the pair."""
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
    # beyond the paper (tdrg/catalog.py): Baird's weights, the stochastic Grid World
    "weight_growth",
    "final_weight_norm",
    "value_error",
    "value_error_fall",
    "final_pbe",
    "pbe_fall",
    "ve_over_pbe",
    "vstar_distance_mdp",
    "policy_agreement",
    "slip_success_rate",
    "slip_success_gap",
    "slip_success_model_gap",
    "terminal_bsg_share_mean",
)
"""Quantities that are a run's last logged value of the metric of that name (docs/mlflow.md)."""
GRID_QUANTITIES = (
    "V_nonterminal_mean",
    "V_nonterminal_min",
    "V_nonterminal_max",
    "V_goal",
    "V_all_fall",
    "traps_highest",
    "goal_lowest",
    "V_goal_trend",
    "V_all_rise_early",
    "V_monotone_share",
    "V_spike_early",
)
"""Grid World cell values at the end, from V_s{i} and env.layout (NaN without a map); the goal's
late-minus-early change, whether every cell rose over the first tenth of training, the share
of non-terminal cells with a rising path to the goal (the paper's monotonicity) and the early
peak of the mean value above both its ends."""
QUANTITIES = (
    *FINAL_METRICS,
    # histories: trend (late minus early half; loss on log10), late mean, shape
    "reward",
    "loss",
    "reward_late",
    "loss_rises_late",
    # robustness curve (step = alpha index): mean over alphas, decrement R(0) - R(alpha>0)
    "robust_mean",
    "robust_decrement",
    "robust_small_drop",
    *GRID_QUANTITIES,
    # continuation runs: the largest early loss over the higher of the parent's and own level
    "loss_max_early",
    "parent_final_loss",
    "parent_goal_reached",
    "loss_spike_ratio",
)
"""Per-run quantities a claim may name (computed by the report from the store)."""
FAILED_RULES = ("fail", "meet", "exclude")
"""What a diverged (FAILED) run is to a count claim: a run that fails its condition, one that
meets it (a bad outcome: it learnt no good policy), or one left
out (and counted on the row)."""


class ClaimsError(ValueError):
    """conf/claims.yaml is not usable: the message is one line."""


@dataclass(frozen=True)
class Claim:
    """One quantitative claim of the paper (fields as documented in conf/claims.yaml)."""

    id: str
    experiment: str
    figure: str
    kind: str
    text: str = ""
    metric: str = ""
    method: str = ""
    a: str = ""
    b: str = ""
    direction: str = ""
    condition: str = ""
    scale: str = ""
    paper: Any = None
    tol: float | None = None
    log_tol: float | None = None
    margin: float | None = None
    failed: str = "fail"
    of: tuple[str, ...] = ()
    select: dict[str, str] = field(default_factory=dict)
    sesoi: dict[str, Any] | None = None
    """The smallest effect of interest, `{value, reason}`: a paired claim is contradicted when
    its effect is significantly below `value` (a joint claim: when the share of pairs showing
    every event is); its reason comes from the paper or the measurement's resolution."""
    events: tuple[dict[str, str], ...] = ()
    """A joint claim's per-pair events: `{metric, direction, scale}` each, a against b."""
    outcome: str = ""
    """An association claim's second quantity (the first is `metric`)."""
    rule: str = ""
    """A per_alpha claim's count rule over pairs: `all` (every pair) or `typical` (most)."""
    given: str = ""
    """A count claim over only the runs meeting `given` (RG's runs that miss the goal): the
    others, and diverged runs (whose values are unknown), are left out and counted on the row."""
    quote: str = ""
    """The paper's words, verbatim (whitespace aside) from td-vs-rg.tex at `line`."""
    line: int | None = None
    reading: str = ""
    """How the claim reads the quote as a test (what `text` said before quotes were split)."""

    @property
    def sesoi_value(self) -> float:
        """The SESOI's value (0 where the claim declares none)."""
        return float((self.sesoi or {}).get("value", 0.0))


FIELDS = tuple(f.name for f in dataclasses.fields(Claim))


def load(path: Path | None = None) -> list[Claim]:
    """Every claim of the file (default conf/claims.yaml), checked: ClaimsError (one line)
    names the first bad one."""
    path = path or CLAIMS_FILE
    raw = _read(path)
    if not isinstance(raw, dict) or not isinstance(raw.get("claims"), list):
        raise ClaimsError(f"{path}: expected a top-level `claims:` list")
    claims = [_claim(path, i, c) for i, c in enumerate(raw["claims"])]
    ids = [c.id for c in claims]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ClaimsError(f"{path}: claim id {dup[0]} repeats")
    for c in claims:
        try:
            check(c, set(ids))
        except ValueError as e:
            raise ClaimsError(f"{path}: {e}") from None
    for scale, cal in calibrated(path).items():
        if missing := sorted(set(cal) - set(ids)):
            raise ClaimsError(f"{path}: calibrated.{scale}: unknown claim {missing[0]}")
    return claims


def file_hash(path: Path | None = None) -> str:
    """The sha256 of the claims file's bytes: a plan records the claims it was judged by."""
    return hashlib.sha256((path or CLAIMS_FILE).read_bytes()).hexdigest()


def calibrated(path: Path | None = None) -> dict[str, tuple[str, ...]]:
    """{scale: the claims whose quantity that scale was tuned on} (the file's `calibrated:`):
    a row of those claims at that scale is labelled "calibrated", never "reproduced"."""
    path = path or CLAIMS_FILE
    raw = _read(path) or {}
    out: dict[str, tuple[str, ...]] = {}
    for scale, entry in (raw.get("calibrated") or {}).items():
        ok = isinstance(entry, dict) and set(entry) == {"claims", "reason"}
        if scale not in SCALES or not ok or not str(entry["reason"]).strip():
            raise ClaimsError(f"{path}: calibrated.{scale}: a scale with `claims` and `reason`")
        out[scale] = tuple(entry["claims"])
    return out


def from_plan(row: dict[str, Any]) -> Claim:
    """A claim as a study's plan stored it (tdrg/report/study.py), checked like the file's."""
    known = {k: v for k, v in row.items() if k in FIELDS}
    c = Claim(
        **{**known, "of": tuple(known.get("of", ())), "events": tuple(known.get("events", ()))}
    )
    check(c)
    return c


def _read(path: Path) -> Any:
    """The file's YAML; a syntax error or an unreadable file is a one-line ClaimsError."""
    try:
        return yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        what = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ClaimsError(f"{path}:{where}: YAML syntax error: {what}") from None
    except OSError as e:
        raise ClaimsError(f"{path}: {e.strerror}") from None


def _claim(path: Path, i: int, c: Any) -> Claim:
    """The i-th entry of the file as a Claim (its fields known; not yet checked)."""
    cid = c.get("id", f"#{i + 1}") if isinstance(c, dict) else f"#{i + 1}"
    if not isinstance(c, dict):
        raise ClaimsError(f"{path}: claim {cid}: not a mapping")
    unknown = sorted(set(c) - set(FIELDS))
    if unknown:
        raise ClaimsError(
            f"{path}: claim {cid}: unknown field {unknown[0]!r} (known: {', '.join(FIELDS)})"
        )
    try:
        return Claim(**{**c, "of": tuple(c.get("of", ())), "events": tuple(c.get("events", ()))})
    except TypeError as e:
        raise ClaimsError(f"{path}: claim {cid}: {e}") from None


def _need(c: Claim, ok: bool, what: str) -> None:
    if not ok:
        raise ValueError(f"claim {c.id}: {what}")


def check(c: Claim, ids: set[str] | None = None) -> None:
    """Raise ValueError if the claim lacks what its kind needs."""
    _need(c, c.kind in KINDS, f"kind {c.kind!r} is not one of {', '.join(KINDS)}")
    _check_words(c)
    if c.kind in DIRECTIONS:
        _need(c, c.direction in DIRECTIONS[c.kind], f"direction {c.direction!r}")
    if c.kind in ("paired", "value", "trend", "association"):
        _need(c, c.metric in QUANTITIES, f"metric {c.metric!r} is not a known quantity")
    _check_sesoi(c)
    _check_joint(c)
    if c.kind == "association":
        _need(c, c.outcome in QUANTITIES, f"outcome {c.outcome!r} is not a known quantity")
    _need(
        c,
        (c.rule in ("all", "typical")) == (c.kind == "per_alpha"),
        "a per_alpha claim (and only it) has `rule: all | typical`",
    )
    _need(c, c.scale in ("", "log10"), f"scale {c.scale!r}")
    _need(c, c.failed in FAILED_RULES, f"failed {c.failed!r} is not one of {FAILED_RULES}")
    _check_methods(c)
    _check_counts(c)
    _check_value(c)
    if c.kind == "conjunction":
        _need(c, len(c.of) >= 2, "a conjunction needs two or more claims `of`")
        if ids is not None:
            missing = [i for i in c.of if i not in ids]
            _need(c, not missing, f"conjunction of unknown claim {missing[:1]}")
    _need(
        c,
        set(c.select) <= {"stage"} and c.select.get("stage", "first") in ("first", "second"),
        f"select {c.select!r}",
    )


def _check_words(c: Claim) -> None:
    """A claim of the paper (figure F...) quotes it (`quote`, `line`) and says how it reads the
    quote (`reading`); a claim beyond it (B...) states its source in `text`."""
    if c.figure.startswith("F"):
        _need(c, bool(c.quote), "a claim of the paper needs its verbatim `quote`")
        _need(c, isinstance(c.line, int) and c.line > 0, "needs the quote's `line` in the paper")
        _need(c, bool(c.reading), "needs its `reading` (how the claim tests the quote)")
    else:
        _need(c, bool(c.text), "needs its source and statement in `text`")


def shown(c: Claim) -> str:
    """The claim's words on the page: the quote with its line and the reading, or the text."""
    if c.quote:
        return f"“{c.quote}” (td-vs-rg.tex l. {c.line}) — reading: {c.reading}"
    return c.text


def _check_sesoi(c: Claim) -> None:
    """Paired (greater, less), McNemar and joint claims declare a SESOI with its reason; a
    non-inferiority claim's margin is its SESOI."""
    need = c.kind in ("joint", "mcnemar") or (c.kind == "paired" and c.direction != "greater_equal")
    if need:
        _need(c, isinstance(c.sesoi, dict), "needs `sesoi: {value, reason}`")
    if c.sesoi is None:
        return
    _need(c, c.kind in ("paired", "joint", "trend", "mcnemar"), f"a {c.kind} claim takes no sesoi")
    _need(c, c.direction != "greater_equal", "a non-inferiority claim's margin is its sesoi")
    v, why = c.sesoi.get("value"), c.sesoi.get("reason")
    _need(c, set(c.sesoi) == {"value", "reason"}, "sesoi is `{value, reason}`")
    _need(c, isinstance(v, int | float) and v > 0, "sesoi value must be a positive number")
    _need(c, isinstance(why, str) and bool(why.strip()), "sesoi needs its reason")
    if c.kind == "joint":
        _need(c, v < 1, "a joint claim's sesoi is a share of pairs, below 1")


def _check_joint(c: Claim) -> None:
    """A joint claim: two or more events, each a known metric, a direction and a scale."""
    if c.kind != "joint":
        _need(c, not c.events, f"a {c.kind} claim takes no events")
        return
    _need(c, len(c.events) >= 2, "a joint claim needs two or more `events`")
    for e in c.events:
        ok = isinstance(e, dict) and set(e) <= {"metric", "direction", "scale"}
        _need(c, ok, f"event {e!r}: keys metric, direction, scale")
        _need(c, e.get("metric") in QUANTITIES, f"event metric {e.get('metric')!r}")
        _need(c, e.get("direction") in EVENT_DIRECTIONS, f"event direction {e.get('direction')!r}")
        _need(c, e.get("scale", "") in ("", "log10"), f"event scale {e.get('scale')!r}")


def _check_methods(c: Claim) -> None:
    """Paired kinds name methods a and b (greater_equal a margin); the others one method."""
    if c.kind in ("paired", "mcnemar", "joint", "per_alpha"):
        _need(c, bool(c.a and c.b), "needs methods a and b")
    elif c.kind == "association":
        pass  # every run of the group, whatever its method
    elif c.kind != "conjunction":
        _need(c, bool(c.method), "needs a method")
    if c.kind == "paired" and c.direction == "greater_equal":
        _need(c, isinstance(c.margin, int | float) and c.margin >= 0, "greater_equal needs margin")


def _check_counts(c: Claim) -> None:
    """Count kinds: a condition, the paper's {k, n}; `all` is k = n, `typical` is 1 of 1."""
    if c.kind in ("mcnemar", "rate", "all", "typical"):
        _need(c, bool(c.condition), f"a {c.kind} claim needs a condition")
    _need(c, not c.given or c.kind in ("rate", "all", "typical"), "only count claims take given")
    if c.kind == "joint" and c.paper is not None:
        ok = isinstance(c.paper, dict) and 0 <= c.paper.get("k", -1) <= c.paper.get("n", -1)
        _need(c, ok, "a joint claim's paper share of pairs is {k, n}")
    if c.kind in ("rate", "all", "typical"):
        _need(
            c,
            isinstance(c.paper, dict) and 0 <= c.paper.get("k", -1) <= c.paper.get("n", -1),
            "the paper's value is {k, n} with 0 <= k <= n",
        )
    if c.kind == "all":
        _need(
            c,
            c.paper["k"] == c.paper["n"],
            "an `all` claim is the paper's k = n (state the condition that every run meets)",
        )
    if c.kind == "typical":
        most = "a typical claim is the paper's one example {k: 1, n: 1} or its count with k > n / 2"
        _need(c, c.paper == {"k": 1, "n": 1} or 2 * c.paper["k"] > c.paper["n"] > 1, most)


def _check_value(c: Claim) -> None:
    """A value claim: the paper's number and a positive tolerance (decades on log10)."""
    if c.kind != "value":
        return
    _need(c, isinstance(c.paper, int | float), "needs the paper's number")
    if c.scale == "log10":
        _need(c, isinstance(c.log_tol, int | float) and c.log_tol > 0, "needs log_tol (decades)")
    else:
        _need(c, isinstance(c.tol, int | float) and c.tol > 0, "needs tol")
