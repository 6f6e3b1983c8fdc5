"""Groups of runs that mean one thing: one code version and one numbers-defining config.

A group is every counted run (FINISHED, or FAILED by divergence) that shares env, setting, γ,
scale, the seed base (`tdrg.seed_base`: held-out seeds stay apart unless pooled), the full code
version (`tdrg.code_version`: a content hash of the numbers-defining code), the stage (first, or
continued from another run) and every other param that changes a run's numbers; TD and RG of one
seed differ only in the method, so they pair within a group. A group is matched to the paper
experiments whose composed preset has the same config (by config, not by tag): the claims of
those experiments apply to it. `groups(store)` is what the figures code calls.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import lru_cache

import pandas as pd

from tdrg import catalog
from tdrg.report.query import Store
from tdrg.tracking.names import (
    OLD_TAGS,
    TAG_CODE_VERSION,
    TAG_COMMIT,
    TAG_ENV,
    TAG_EXPERIMENT,
    TAG_INIT_RUN,
    TAG_REASON,
    TAG_RUN_KEY,
    TAG_SCALE,
    TAG_SEED_BASE,
    TAG_STUDY,
    column,
)
from tdrg.tracking.params import applicable

NOT_NUMBERS = (
    "tracking.",
    "checkpoint.",
    "train.progress",
    "resume",
    "seed",
    "method.name",
    "init_fingerprint",
    "init.",
    "experiment.",
    "trials",
    "threads",
    "device",
    "scale.note",
    "data.cache_dir",
    "data.second_next",  # follows from method.name (rg_ds): its runs pair with TD's and RG's
    "data.size",
    "data.distinct_states",
    "data.n_episodes",
    "model.n_params",
    "eval.figures",
)
"""Param prefixes that do not change a run's numbers, or vary inside one comparison (seed,
method, init), or are measured from the run (data.size, model.n_params)."""
DIVERGED = "DivergedError"
"""The status reason of a run the divergence guard stopped (tdrg/training/loop.py)."""


@dataclass
class Group:
    """One code version and one numbers-defining config; `runs` one row per counted run."""

    key: str
    label: str
    runs: pd.DataFrame
    fields: dict = field(default_factory=dict)
    overrides: dict[str, str] = field(default_factory=dict)
    """Params that differ from the matched preset (or the env's base config when none)."""
    experiments: list[str] = field(default_factory=list)
    """Paper experiments whose preset config this group's config is."""
    excluded: pd.DataFrame | None = None
    """Runs of this config left out of every statistic (killed, failed other than by
    divergence, running), with their status: counted on each row."""


def number_params(row: pd.Series) -> dict[str, str]:
    """The params of a run that define its numbers and apply to it (tdrg.tracking.params; an
    older run logged every config key), less NOT_NUMBERS."""
    out = {}
    for k, v in row.items():
        if not isinstance(k, str) or not k.startswith("params."):
            continue
        if v is None or (isinstance(v, float) and v != v):
            continue
        out[k[len("params.") :]] = str(v)
    return {k: v for k, v in applicable(out).items() if not k.startswith(NOT_NUMBERS)}


def stage(row: pd.Series) -> str:
    parent = row.get(column(TAG_INIT_RUN))
    return "second" if isinstance(parent, str) and parent else "first"


def diverged(runs: pd.DataFrame) -> pd.Series:
    reason = runs.get(column(TAG_REASON), pd.Series("", index=runs.index))
    return (runs["status"] == "FAILED") & reason.fillna("").astype(str).str.startswith(DIVERGED)


def counted(store: Store) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(runs that count: FINISHED or diverged, each run key once (the latest); the others)."""
    r = store.runs
    if r.empty:
        return r, r
    keep = (r["status"] == "FINISHED") | diverged(r)
    c = r[keep]
    key = pd.Series("", index=c.index)
    for tag in (OLD_TAGS[TAG_RUN_KEY], TAG_RUN_KEY):  # the run key under its old and new name
        if column(tag) in c:
            v = c[column(tag)].fillna("").astype(str)
            key = key.where(v == "", v)
    keyed = key[key != ""].to_frame("key").join(c["start_time"])
    keyed = keyed.sort_values("start_time", kind="stable")
    repeated = keyed[keyed.duplicated("key", keep="last")]
    c = c.drop(repeated.index)
    return c, r.drop(c.index)


def code_of(row) -> str:
    """The run's code version (`tdrg.code_version`); a run written before it carries only its
    git commit (`tdrg.git_commit`, `+dirty` included), which then stands in."""
    for tag in (TAG_CODE_VERSION, TAG_COMMIT):
        v = row.get(column(tag))
        if isinstance(v, str) and v:
            return v
    return "?"


POOLED = "pooled"
"""The seed-base field of every group when the report pools seed ranges (`--pool-seeds`)."""


def seed_base(row: pd.Series) -> str:
    """The run's seed base tag ("0" where the run predates it or ran outside a preset)."""
    v = row.get(column(TAG_SEED_BASE))
    return v if isinstance(v, str) and v else "0"


def _key_fields(row: pd.Series, pool_seeds: bool = False) -> dict:
    p = number_params(row)
    scale = row.get(column(TAG_SCALE)) or p.get("scale.name", "?")
    tagged = row.get(column(TAG_EXPERIMENT))
    study = row.get(column(TAG_STUDY))
    return {
        "preset": tagged if isinstance(tagged, str) else "",
        "study": study if isinstance(study, str) else "",
        "seeds": POOLED if pool_seeds else seed_base(row),
        "env": p.get("env.name", row.get(column(TAG_ENV), "?")),
        "setting": p.get("setting.name", "?"),
        "gamma": p.get("gamma", "?"),
        "scale": scale if isinstance(scale, str) else "?",
        "code": code_of(row),
        "stage": stage(row),
        "config": hashlib.sha256(json.dumps(p, sort_keys=True).encode()).hexdigest()[:10],
    }


def _numbers(params: dict[str, str] | None) -> dict[str, str] | None:
    if params is None:
        return None
    return number_params(pd.Series({f"params.{k}": v for k, v in params.items()}))


def preset_methods(experiment: str) -> tuple[str, ...]:
    """The methods a preset's sweep trains (conf/presets.json; () for an unknown preset)."""
    p = catalog.preset(experiment)
    return tuple(p["methods"]) if p else ()


def preset_seed_base(experiment: str) -> str:
    """The seed base a preset sweeps from when none is given ("0" for an unknown preset):
    Mountain Car's and Cart Pole's lie past the seeds they were tuned on."""
    p = catalog.preset(experiment)
    return str(p["seed_base"]) if p else "0"


@lru_cache(maxsize=256)
def _preset_numbers(experiment: str, scale: str, method: str) -> tuple | None:
    got = _numbers(catalog.preset_params(experiment, scale, method))
    return tuple(sorted(got.items())) if got is not None else None


def preset_params(experiment: str, scale: str, method: str) -> dict[str, str] | None:
    """The numbers-defining params of a preset's runs at `scale` with `method`, read from the
    composed presets (conf/presets.json), never composed here."""
    got = _preset_numbers(experiment, scale, method)
    return dict(got) if got is not None else None


def base_params(env: str, setting: str, scale: str) -> dict[str, str] | None:
    return _numbers(catalog.base_params(env, setting, scale))


def differences(ours: dict[str, str], ref: dict[str, str]) -> dict[str, str]:
    """Our params that differ from the reference (keys both know)."""
    return {k: v for k, v in sorted(ours.items()) if k in ref and ref[k] != v}


def groups(
    store: Store, experiments: list[str] | None = None, pool_seeds: bool = False
) -> list[Group]:
    """Every group of counted runs in the store, each matched to its paper experiments.

    `experiments`: the candidates to match (default: every preset of tdrg.paper);
    `pool_seeds`: one group across seed bases (held-out seeds judged with the others)."""
    cands = list(experiments or (*catalog.EXPERIMENTS, *catalog.BEYOND_EXPERIMENTS))
    runs, other = counted(store)
    if runs.empty:
        return []
    fields = pd.DataFrame(
        [_key_fields(r, pool_seeds) for _, r in runs.iterrows()], index=runs.index
    )
    cols = list(fields.columns)
    out: list[Group] = []
    by_run: dict[str, Group] = {}
    for stage_name in ("first", "second"):  # firsts first: continued runs look up their parents
        part = fields[fields["stage"] == stage_name]
        if part.empty:
            continue
        for vals, idx in part.groupby(cols, sort=True).groups.items():
            g = _group(dict(zip(cols, vals, strict=True)), runs.loc[idx], cands, by_run)
            out.append(g)
            for rid in g.runs["run_id"]:
                by_run[rid] = g
    for g in out:  # runs of the same config that do not count (killed, failed otherwise)
        g.excluded = _excluded_like(g, other, pool_seeds)
    return out


def _group(f: dict, g_runs: pd.DataFrame, cands: list[str], by_run: dict[str, Group]) -> Group:
    """The group of runs `g_runs` (key fields `f`), matched and labelled. A first-stage group
    is judged as each preset whose config at some scale is its own (its tagged scale first):
    a sensitivity setting that is the paper-scale preset's config is judged at paper scale."""
    row = g_runs.iloc[0]
    ours = number_params(row)
    method = str(row.get("params.method.name", "td"))
    if f["stage"] == "first":
        methods = set(g_runs.get("params.method.name", pd.Series(dtype=str)).dropna())
        own = [] if _tagged_elsewhere(g_runs, cands) else [f["preset"]]
        matched, at = _matches(f, ours, method, methods, cands, own)
        if at != f["scale"]:
            f = {**f, "scale": at, SCALE_TAG: f["scale"]}
    else:  # continued runs: the experiments of the runs they continue
        parents = g_runs[column(TAG_INIT_RUN)].map(by_run.get)
        matched = sorted({e for p in parents.dropna() for e in p.experiments})
    ref = _reference(f, matched, row, cands, method)
    over = differences(ours, ref) if ref is not None else {}
    if SCALE_TAG in f:
        over.pop("scale.name", None)  # the tag's name, not a number
    return Group(
        key=f"{f['env']}-{f['setting']}-g{f['gamma']}-{f['scale']}-{short(f['code'])}"
        f"-{f['stage']}-{f['config']}"
        + ("" if f["seeds"] in ("0", POOLED) else f"-s{f['seeds']}")
        + (f"-{f['preset']}" if f["preset"] else "")
        + (f"-study-{f['study']}" if f.get("study") else "")
        + (f"-as-{f['scale']}" if SCALE_TAG in f else ""),
        label=label(f, matched, over, seeds_of(g_runs)),
        runs=g_runs,
        fields=f,
        overrides=over,
        experiments=matched,
    )


SCALE_TAG = "scale_tag"
"""A group's field holding its runs' own `tdrg.scale` tag, where their config is another
scale's preset config (the group's `scale` is then the one it is judged at)."""


def _matches(
    f: dict, ours: dict[str, str], method: str, methods: set, cands: list[str], own: list[str]
) -> tuple[list[str], str]:
    """The candidate presets whose config at one scale is `ours` (the scale tag aside), and
    that scale: the runs' tagged scale first, then the others in catalog order. A run tagged
    with a candidate preset matches that preset alone (`own`: [tag], or [""] untagged; [] for
    a preset of its own such as gridworld_sensitivity, which any candidate may match)."""
    mine = {k: v for k, v in ours.items() if k != "scale.name"}
    for scale in dict.fromkeys([f["scale"], *catalog.SCALES]):
        matched = []
        for e in cands:
            if not methods <= set(preset_methods(e)):
                continue
            if own and own[0] not in ("", e) and e not in catalog.SWEPT_WITHIN.get(own[0], ()):
                continue  # a preset's runs are its own, even where configs agree
            ref = preset_params(e, scale, method)
            if ref is not None and not differences(mine, ref):
                matched.append(e)
        if matched:
            return matched, scale
    return [], f["scale"]


def _tagged_elsewhere(g_runs: pd.DataFrame, cands: list[str]) -> bool:
    """Every run carries an experiment tag that names none of the candidates."""
    tags = g_runs.get(column(TAG_EXPERIMENT), pd.Series(dtype=object))
    named = tags.dropna().astype(str)
    return len(named) == len(g_runs) and len(named) > 0 and not set(named) & set(cands)


def _reference(
    f: dict, matched: list[str], row: pd.Series, cands: list[str], method: str
) -> dict[str, str] | None:
    """The params a first-stage group's overrides are read against: its matched preset, else
    the preset it is tagged with, else its env's base config; None for continued runs."""
    if f["stage"] != "first":
        return None
    if matched:
        return preset_params(matched[0], f["scale"], method)
    ref = None
    tagged = row.get(column(TAG_EXPERIMENT))
    if isinstance(tagged, str) and tagged in cands:
        ref = preset_params(tagged, f["scale"], method)
    if ref is None:
        ref = base_params(f["env"], f["setting"], f["scale"])
    return ref


def _excluded_like(g: Group, other: pd.DataFrame, pool_seeds: bool = False) -> pd.DataFrame:
    if other.empty:
        return other
    key = dict(g.fields)
    if SCALE_TAG in key:  # judged at another scale: its runs' own fields have their tag's
        key["scale"] = key.pop(SCALE_TAG)
    same = [
        i
        for i, r in other.iterrows()
        if _key_fields(r, pool_seeds) == key and "params.seed" in other
    ]
    return other.loc[same]


def short(commit: str) -> str:
    """The first 12 hex digits of a code version or commit, and what follows (`+dirty`)."""
    sha, _, rest = commit.partition("+")
    return sha[:12] + (f"+{rest}" if rest else "")


def seeds_of(runs: pd.DataFrame) -> str:
    """'seeds 0-7' (a contiguous range), 'seeds 0-3, 10-11' otherwise; '' without seeds."""
    raw = pd.to_numeric(runs.get("params.seed", pd.Series(dtype=str)), errors="coerce").dropna()
    seeds = sorted({int(x) for x in raw})
    if not seeds:
        return ""
    spans: list[list[int]] = []
    for s in seeds:
        if spans and s == spans[-1][1] + 1:
            spans[-1][1] = s
        else:
            spans.append([s, s])
    return "seeds " + ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in spans)


def label(f: dict, matched: list[str], over: dict[str, str], seeds: str = "") -> str:
    """'td_vs_rg_gridworld · gridworld offline γ=0.95 · quick · seeds 0-7 · 5ad4066ac989'."""
    what = " + ".join(matched) if matched else "no preset"
    at = f"{f['scale']} scale"
    if SCALE_TAG in f:
        at += f" (its runs tagged {f[SCALE_TAG]}: their config is the {f['scale']} preset's)"
    parts = [what, f"{f['env']} {f['setting']} γ={f['gamma']}", at]
    if seeds:
        parts.append(seeds + (" (seed bases pooled)" if f.get("seeds") == POOLED else ""))
    parts.append(short(f["code"]))
    if f["stage"] == "second":
        parts.append("continued runs")
    if f.get("study"):
        parts.append(f"confirmatory study {f['study']}")
    if over:
        shown = [f"{k}={v}" for k, v in list(over.items())[:6]]
        more = f" (+{len(over) - 6} more)" if len(over) > 6 else ""
        parts.append("overrides " + " ".join(shown) + more)
    return " · ".join(parts)
