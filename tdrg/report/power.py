"""How many runs would decide a claim: the smallest n at which its rule has 80 % power.

The effect is ours where our runs give one (the row says "our effect"), else the paper's own
(its value, its count; for a paired claim, where the paper prints no spread, P(A > B) = 0.84
assumed, Φ(1): d_z = 1 on normal differences). Counts, sign tests and joint claims are exact
binomial sums; a value claim is simulated (fixed seed); an association uses Fisher's z.

Power is after multiplicity where a family is given (`need(..., tests=m)`): the test must reach
p < 0.05 / m, Bonferroni's level, the first step of Holm's and so a lower bound on the power
Holm gives over the family's m tests (two per judged claim: for it and against it).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats as sps

from tdrg.report import stats
from tdrg.report.claims import Claim, load

POWER = 0.8
GRID = (*range(2, 101), *range(110, 501, 10), *range(600, 2001, 100), 3000, 5000)
REPLICATES = 1000
ASSUMED_DZ = 1.0
PAIR_KINDS = ("paired", "mcnemar", "joint", "per_alpha")
"""Kinds whose n counts TD/RG pairs, not runs."""
MCNEMAR_MAX = 1000
"""The exact McNemar power sum is searched up to this many pairs."""


@dataclass
class Need:
    n: int | None
    """Runs (pairs for paired claims) at which the rule decides with 80 % power; None: not
    within 5000."""
    decision: str
    """The verdict the effect points to (reproduced or contradicted)."""
    basis: str


def _first(power_at, lo: int = 2, hi: int = GRID[-1]) -> int | None:
    """The smallest grid n >= lo with power >= 80 %, by bisection (power grows with n, up to
    the saw-tooth of discrete tests); None when even the largest n falls short."""
    ns = [n for n in GRID if lo <= n <= hi]
    if power_at(ns[-1]) < POWER:
        return None
    i, j = 0, len(ns) - 1  # power(ns[j]) >= POWER
    while i < j:
        k = (i + j) // 2
        if power_at(ns[k]) >= POWER:
            j = k
        else:
            i = k + 1
    return ns[j]


def hit(r: dict, code: int, level: float = stats.ALPHA) -> np.ndarray:
    """Where a rule's outcome (a *_codes dict) is `code` with its p below `level`."""
    p = r["p_rep"] if code == stats.REP else r["p_con"]
    return (np.asarray(r["code"]) == code) & (np.asarray(p) < level)


def value_need(
    target: float, tol: float, mu: float, sd: float, basis: str, level: float = stats.ALPHA
) -> Need:
    code = stats.REP if abs(mu - target) < tol else stats.CON
    rng = np.random.default_rng(stats.SEED)

    def pw(n: int) -> float:
        x = rng.normal(mu, sd, size=(REPLICATES, n))
        return float(np.mean(hit(stats.equivalence_codes(x, target, tol), code, level)))

    return Need(_first(pw, stats.MIN_VALUE_N), stats.CODE[code], basis)


def _exact(codes_of, p: float, code: int, lo: int, level: float = stats.ALPHA) -> int | None:
    def pw(n: int) -> float:
        k = np.arange(n + 1)
        return float(np.sum(sps.binom.pmf(k, n, p) * hit(codes_of(k, n), code, level)))

    return _first(pw, lo)


def rate_need(pk: int, pn: int, p: float, basis: str, level: float = stats.ALPHA) -> Need:
    code = stats.REP if abs(p - pk / pn) < stats.RATE_BAND else stats.CON
    n = _exact(lambda k, n: stats.rate_codes(k, n, pk, pn), p, code, stats.MIN_PAIRS, level)
    return Need(n, stats.CODE[code], basis)


def all_need(
    rate: float, basis: str, bound: float = stats.EXCEPTION_BOUND, level: float = stats.ALPHA
) -> Need:
    code = stats.REP if rate < bound else stats.CON
    return Need(
        _exact(lambda e, n: stats.all_codes(e, n, bound), rate, code, 1, level),
        stats.CODE[code],
        basis,
    )


def typical_need(
    share: float, basis: str, null: float = stats.TYPICAL_SHARE, level: float = stats.ALPHA
) -> Need:
    """Runs at which k ~ Bin(n, share) decides against the `null` share (typical claims at
    1/2; a sign test's count at 1/2; a joint claim's count at its SESOI share)."""
    if share == null:
        return Need(None, stats.INCONCLUSIVE, basis + " (no effect)")
    code = stats.REP if share > null else stats.CON
    return Need(
        _exact(lambda k, n: stats.typical_codes(k, n, null), share, code, 1, level),
        stats.CODE[code],
        basis,
    )


ASSUMED_P_IMPROVE = float(sps.norm.cdf(ASSUMED_DZ))
"""P(A > B) where the paper gives no spread: Φ(1) = 0.84, d_z = 1 on normal differences."""


def _sign_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    """A paired claim or trend, the exact sign tests: contradiction where P(effect > SESOI) is
    below 1/2 (it wins when both tests would decide), else reproduction from P(effect > 0)."""
    pr, pc = nums.get("pi_rep", math.nan), nums.get("pi_con", math.nan)
    if n_ours >= 3 and math.isfinite(pc) and pc < 0.5:
        return typical_need(pc, "our values, P(effect > SESOI)", 0.5, level)
    if n_ours >= 3 and math.isfinite(pr):
        return typical_need(pr, "our values, P(effect > 0)", 0.5, level)
    return typical_need(
        ASSUMED_P_IMPROVE,
        f"an assumed P(A > B) = {ASSUMED_P_IMPROVE:.2f} (no spread printed)",
        0.5,
        level,
    )


def _joint_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    """A joint claim: its count of pairs against the SESOI share."""
    if n_ours and "k" in nums:
        return typical_need(nums["k"] / n_ours, "our share of pairs", c.sesoi_value, level)
    if isinstance(c.paper, dict) and c.paper.get("n"):
        share = c.paper["k"] / c.paper["n"]
        basis = f"the paper's share of pairs, {share:.3f}"
        return typical_need(share, basis, c.sesoi_value, level)
    return Need(None, stats.INCONCLUSIVE, "the paper gives no share of pairs")


def _per_alpha_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    """A per_alpha claim: its count of pairs under the all or typical rule."""
    if c.rule == "all":
        return _all_need(c, nums, n_ours, level)
    return _typical_need(c, nums, n_ours, level)


def _assoc_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    """An association: Fisher's z, n = ((z_0.95 + z_0.80) / atanh(rho))^2 + 3 at our rho."""
    rho = nums.get("rho", math.nan)
    if not math.isfinite(rho) or rho == 0:
        return Need(None, stats.INCONCLUSIVE, "no correlation yet")
    z = (sps.norm.ppf(1 - level) + sps.norm.ppf(POWER)) / abs(math.atanh(min(abs(rho), 0.999)))
    want = (rho > 0) == (c.direction == "greater")
    return Need(int(math.ceil(z**2 + 3)), stats.CODE[stats.REP if want else stats.CON], "our rho")


def mcnemar_need(p10: float, p01: float, basis: str, level: float = stats.ALPHA) -> Need:
    """Exact: D ~ Bin(n, p10 + p01) discordant pairs, b | D ~ Bin(D, p10 / (p10 + p01))."""
    pd_ = p10 + p01
    if pd_ <= 0 or p10 == p01:
        return Need(None, stats.INCONCLUSIVE, basis + " (no difference)")
    code = stats.REP if p10 > p01 else stats.CON
    share = p10 / pd_

    def pw(n: int) -> float:
        b, dd = np.arange(n + 1)[None, :], np.arange(n + 1)[:, None]
        valid = b <= dd
        ok = hit(stats.mcnemar_codes(b, np.where(valid, dd - b, 0)), code, level) & valid
        inner = np.sum(sps.binom.pmf(b, dd, share) * ok, axis=1)
        return float(np.sum(sps.binom.pmf(np.arange(n + 1), n, pd_) * inner))

    return Need(_first(pw, stats.MIN_PAIRS, MCNEMAR_MAX), stats.CODE[code], basis)


def need(c: Claim, numbers: dict | None = None, tests: int = 1) -> Need | None:
    """The runs that would decide claim c: at our effect (numbers of a judged row) when they
    define one, else at the paper's; at p < 0.05 / tests (a family of `tests` tests, 1: the
    test alone). None for conjunctions (the largest part decides)."""
    nums = numbers or {}
    rule = NEEDS.get(c.kind)
    if rule is None:
        return None
    nd = rule(c, nums, int(nums.get("n", 0) or 0), stats.ALPHA / max(tests, 1))
    if tests > 1:
        nd.basis += f"; at 0.05 / {tests}, its family's {tests} tests"
    return nd


def _value_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    target, tol = (math.log10(abs(c.paper)), c.log_tol) if c.scale == "log10" else (c.paper, c.tol)
    sd = nums.get("sd", math.nan)
    if n_ours >= 2 and math.isfinite(sd) and sd > 0:
        return value_need(target, tol, nums["mean"], sd, "our mean and spread", level)
    return value_need(target, tol, target, tol, "the paper's value, spread = tol assumed", level)


def mcnemar_sesoi_need(
    p10: float, p01: float, sesoi: float, basis: str, level: float = stats.ALPHA
) -> Need:
    """Pairs at which the McNemar rule's contradiction (the upper bound on p10 - p01 below the
    SESOI) reaches 80 % power: simulated, REPLICATES multinomial draws per n, fixed seed."""
    rng = np.random.default_rng(stats.SEED)

    def pw(n: int) -> float:
        draws = rng.multinomial(n, [p10, p01, max(0.0, 1 - p10 - p01)], size=REPLICATES)
        r = stats.mcnemar_codes(draws[:, 0], draws[:, 1], n, sesoi)
        return float(np.mean(hit(r, stats.CON, level)))

    return Need(_first(pw, stats.MIN_PAIRS, MCNEMAR_MAX), stats.CONTRADICTED, basis)


def _mcnemar_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    if n_ours >= 1 and nums.get("a_only", 0) + nums.get("b_only", 0) > 0:
        p10, p01 = nums["a_only"] / n_ours, nums["b_only"] / n_ours
        if c.sesoi_value and p10 - p01 < c.sesoi_value:
            basis = "our pairs, below the SESOI"
            return mcnemar_sesoi_need(p10, p01, c.sesoi_value, basis, level)
        return mcnemar_need(p10, p01, "our pairs", level)
    pa, pb = _paper_rates(c)
    return mcnemar_need(pa * (1 - pb), pb * (1 - pa), "the paper's counts, independent", level)


def _rate_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    pk, pn = c.paper["k"], c.paper["n"]
    if n_ours:
        return rate_need(pk, pn, nums["k"] / n_ours, "our rate", level)
    return rate_need(pk, pn, pk / pn, "the paper's rate", level)


PLANNED_EXCEPTIONS = 0.25
"""Without runs, an `all` claim is planned at an exception rate of a quarter of its bound (5 %
at 0.2), not at none: a perfect record is what the paper reports, not what a replication can
count on (issue 32 finding 7: 37 runs at 0.2, not 14)."""
PLANNED_SHARE = 0.9
"""Without runs, a `typical` claim is planned at 9 in 10 runs showing the paper's example, not
all of them (11 runs, not 5)."""


def _all_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    bound = stats.all_bound(c.paper["n"]) if isinstance(c.paper, dict) else stats.EXCEPTION_BOUND
    if n_ours:
        return all_need(nums["e"] / n_ours, "our exception rate", bound, level)
    rate = PLANNED_EXCEPTIONS * bound
    basis = f"a planned exception rate {rate:g} (a quarter of the bound)"
    return all_need(rate, basis, bound, level)


def _typical_need(c: Claim, nums: dict, n_ours: int, level: float) -> Need:
    if n_ours:
        return typical_need(nums["k"] / n_ours, "our share", stats.TYPICAL_SHARE, level)
    if isinstance(c.paper, dict) and c.paper.get("n", 1) > 1:  # the paper's count: its share
        share = c.paper["k"] / c.paper["n"]
        return typical_need(share, f"the paper's share {share:g}", stats.TYPICAL_SHARE, level)
    basis = f"a planned share {PLANNED_SHARE} of runs showing it"
    return typical_need(PLANNED_SHARE, basis, stats.TYPICAL_SHARE, level)


NEEDS = {
    "value": _value_need,
    "paired": _sign_need,
    "trend": _sign_need,
    "joint": _joint_need,
    "per_alpha": _per_alpha_need,
    "association": _assoc_need,
    "mcnemar": _mcnemar_need,
    "rate": _rate_need,
    "all": _all_need,
    "typical": _typical_need,
}
"""Per claim kind: (claim, our numbers, our n, the test's level) -> the runs that would decide
it."""


def _paper_rates(c: Claim) -> tuple[float, float]:
    p = c.paper if isinstance(c.paper, dict) else {}
    a, b = p.get("a", [1, 1]), p.get("b", [0, 1])
    return a[0] / a[1], b[0] / b[1]


def limit(c: Claim) -> int:
    """The largest n the search tries for claim c."""
    return MCNEMAR_MAX if c.kind == "mcnemar" else GRID[-1]


def command(experiment: str, trials: int | None = None, scale: str = "quick") -> str:
    """The command that runs an experiment at `scale` (with `trials` there)."""
    extra = f" experiment.trials.{scale}={trials}" if trials else ""
    return f"python -m tdrg.train -m +experiment={experiment} scale={scale}{extra}"


def study_command(experiment: str, trials: int, scale: str = "quick") -> str:
    """The commands that run `trials` more of an experiment the confirmatory way: a new study
    declared on seeds no run has used (B: docs/experiments.md lists the bases taken), judged
    alone. Never `experiment.trials.S=N` on the same group: re-judging a group as it grows is
    optional stopping (tests/report/test_protocol_simulated.py measures both loops)."""
    return (
        f"python -m tdrg.report --declare NAME --scale {scale} --only {experiment} "
        f"--seed-base B --trials {trials} && python -m tdrg.paper --study NAME"
    )


def needs_line(v) -> str:
    """'needs 14 runs for 80 % power (...): `<command>`' for an inconclusive row; a study's
    row says its verdict stands and a new study would be a replication beside it."""
    line = _needs(v)
    if line and getattr(v, "study", ""):
        line += f" (study {v.study}'s verdict stands: a new study would be its replication)"
    return line


def _needs(v) -> str:
    c = v.claim
    if c.kind == "conjunction":
        return ""
    tests = study_tests(c.experiment, _claims())
    nd = need(c, v.decision.numbers if v.decision is not None else None, tests)
    if nd is None:
        return ""
    if nd.n is None:
        return f"not decidable within {limit(c)} runs at {nd.basis}"
    unit = "pairs" if c.kind in PAIR_KINDS else "runs"
    holm = " at 5 % alone; Holm over the report's tests needs more" if "Holm" in v.reason else ""
    head = f"needs {nd.n} {unit} for 80 % power ({nd.basis}; would be {nd.decision}{holm})"
    subset = c.given or (c.condition if c.kind == "value" else "")
    if not subset:
        return f"{head}: a new study on fresh seeds, `{study_command(c.experiment, nd.n, v.scale)}`"
    met, total = v.met or (0, 0)
    if met == 0:
        return f"{head} meeting {subset!r}, and none of this group's runs does"
    trials = conditioned_trials(nd.n, met, total)
    return (
        f"{head} meeting {subset!r}; {met} of {total} runs here do, so about {trials} "
        f"trials: a new study on fresh seeds, `{study_command(c.experiment, trials, v.scale)}`"
    )


def conditioned_trials(n: int, met: int, total: int) -> int:
    """Trials at which the expected count of runs meeting a condition (met of total here)
    reaches n: ceil(n · total / met), never below n."""
    return max(n, math.ceil(n * total / met))


def study_tests(experiment: str, claims: list[Claim]) -> int:
    """The tests of a study of one experiment: two (for and against) per claim it judges."""
    return 2 * sum(1 for c in claims if c.experiment == experiment and c.kind != "conjunction")


@functools.cache
def _claims() -> list[Claim]:
    """claims.yaml as it is now: a new study would be judged by it."""
    return load()


def plan(claims: list[Claim]) -> list[tuple[str, str, str]]:
    """(claim id, kind, what would decide it at the paper's effect) for every claim, at the
    level of a study of its experiment alone (Bonferroni over that study's tests)."""
    rows = []
    by = {c.id: c for c in claims}
    for c in claims:
        nd = need(c, None, study_tests(c.experiment, claims))
        if nd is None and c.kind == "conjunction":
            parts = [
                need(by[i], None, study_tests(by[i].experiment, claims)) for i in c.of if i in by
            ]
            ns = [p.n for p in parts if p is not None]
            most = "never" if None in ns or not ns else f"at least {max(ns)} runs/pairs"
            rows.append((c.id, c.kind, f"{most}: the largest of its parts ({', '.join(c.of)})"))
        elif nd.n is None and nd.decision == stats.INCONCLUSIVE:
            rows.append((c.id, c.kind, f"judged on our runs only ({nd.basis})"))
        elif nd.n is None:
            why = (
                "; the paper's own n leaves its rate wider than ±0.15: only a contradiction "
                "can be reached"
                if c.kind == "rate"
                else ""
            )
            rows.append((c.id, c.kind, f"not within {limit(c)} runs ({nd.basis}{why})"))
        else:
            unit = "pairs" if c.kind in PAIR_KINDS else "runs"
            unit += f" meeting {c.given!r}" if c.given else ""
            rows.append((c.id, c.kind, f"{nd.n} {unit} ({nd.basis}; {nd.decision})"))
    return rows
