"""Groups, pairing and exclusions on a real store: the real CLI at toy sizes (TD vs RG, Grid
World, 2 trials), plus runs written through MlflowClient as training would have written them
(a diverged run, a run of other code, a pair with different init fingerprints)."""

from __future__ import annotations

import dataclasses
import re

import pytest
from mlflow.entities import Metric, Param
from mlflow.tracking import MlflowClient

from tdrg.report import claims, groups, query, verdicts
from tdrg.report.__main__ import main

from . import tiny_store

pytestmark = pytest.mark.slow


def copy_run(c: MlflowClient, s: query.Store, rid: str, status: str = "FINISHED", **change):
    """A new run with `rid`'s params, tags and metrics (histories included), `change`d:
    params by name (seed=...), tags as tag_<name> (tag_tdrg.git_commit=...)."""
    row = s.runs[s.runs["run_id"] == rid].iloc[0]
    exp = row["experiment_id"]
    tags = {k[5:]: str(v) for k, v in row.items() if k.startswith("tags.") and isinstance(v, str)}
    tags.pop("tdrg.run_key", None)  # an older store's name of the run key
    tags.pop("tdrg.process.run_key", None)
    tags.pop("mlflow.runName", None)
    for k, v in change.items():
        if k.startswith("tag_"):
            tags[k[4:]] = v
    params = {k[7:]: v for k, v in row.items() if k.startswith("params.") and isinstance(v, str)}
    params.update({k: str(v) for k, v in change.items() if not k.startswith("tag_")})
    new = c.create_run(exp, tags=tags).info.run_id
    ps = [Param(k, v) for k, v in params.items()]
    for i in range(0, len(ps), 100):
        c.log_batch(new, params=ps[i : i + 100])
    if status == "FINISHED":
        ms = [
            Metric(key, float(v), 0, int(st))
            for key, (sts, vs) in s.histories[rid].items()
            for st, v in zip(sts, vs, strict=True)
        ]
        for i in range(0, len(ms), 900):
            c.log_batch(new, metrics=ms[i : i + 900])
    c.set_terminated(new, status)
    return new


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    root = tmp_path_factory.mktemp("groups-store")
    uri = tiny_store.build(root, {"td_vs_rg_gridworld": ["experiment.trials.quick=2"]})
    s = query.load(uri)
    c = MlflowClient(uri)
    td = s.runs[(s.runs["tags.tdrg.method"] == "td") & (s.runs["params.seed"] == "0")]
    rg = s.runs[(s.runs["tags.tdrg.method"] == "rg") & (s.runs["params.seed"] == "0")]
    td, rg = td["run_id"].iloc[0], rg["run_id"].iloc[0]
    ids = {
        "diverged": copy_run(
            c, s, rg, "FAILED", seed=2, **{"tag_tdrg.status_reason": "DivergedError: loss is nan"}
        ),
        "other_code": copy_run(c, s, td, **{"tag_tdrg.code_version": OTHER_CODE}),
        "td7": copy_run(c, s, td, seed=7),
        "rg7": copy_run(c, s, rg, seed=7, init_fingerprint="0000000000000000"),
    }
    return uri, ids


OTHER_CODE = "0badc0de0badc0de"
"""A code version no checkout has: a run of other numbers-defining code."""


def as_preset(gs):
    """The toy config is no preset's: judge it as td_vs_rg_gridworld's (what the demo is)."""
    return [dataclasses.replace(g, experiments=["td_vs_rg_gridworld"]) for g in gs]


def test_a_run_of_other_code_is_its_own_group_and_a_diverged_run_counts(store):
    uri, ids = store
    gs = groups.groups(query.load(uri))
    other = [g for g in gs if ids["other_code"] in set(g.runs["run_id"])]
    assert len(other) == 1 and len(other[0].runs) == 1
    main_g = [g for g in gs if ids["diverged"] in set(g.runs["run_id"])]
    assert len(main_g) == 1 and main_g[0] is not other[0]
    assert OTHER_CODE[:12] in other[0].label and OTHER_CODE[:12] not in main_g[0].label
    assert "train.steps=40" in main_g[0].label  # the toy overrides name the group
    assert len(main_g[0].runs) == 7  # 4 from the CLI, the diverged one, the seed-7 pair


def test_verdicts_count_the_diverged_run_and_report_the_fingerprint_mismatch(store):
    uri, ids = store
    s = query.load(uri)
    gs = as_preset(groups.groups(s))
    cl = {c.id: c for c in claims.load()}
    want = ["rg_bad_count_gridworld", "td_more_reward_gridworld", "rg_more_bad_gridworld"]
    vs, *_ = verdicts.all_verdicts(s, [cl[i] for i in want], gs)
    main_key = next(g.key for g in gs if ids["diverged"] in set(g.runs["run_id"]))
    row = {v.claim.id: v for v in vs if v.group_key == main_key}
    assert re.match(r"\d+/4\b", row["rg_bad_count_gridworld"].ours)  # 3 RG + the diverged one
    assert "1 diverged runs count as meeting it" in row["rg_bad_count_gridworld"].excluded
    err = row["td_more_reward_gridworld"].error
    assert "seed 7" in err and "init_fingerprint" in err and "0000000000000000" in err
    assert "n=2 pairs" in row["td_more_reward_gridworld"].ours  # seeds 0, 1; 7 left out


def test_a_two_trial_store_decides_nothing_and_says_why(store, tmp_path):
    uri, ids = store
    s = query.load(uri)
    s.runs = s.runs[~s.runs["run_id"].isin(ids.values())]  # the CLI's 2 trials per method
    gs = as_preset(groups.groups(s))
    vs, *_ = verdicts.all_verdicts(s, claims.load(), gs)
    judged = [v for v in vs if v.verdict != verdicts.NOT_RUN]
    assert judged, "no claim was judged"
    for v in judged:
        assert v.verdict == verdicts.INCONCLUSIVE, (v.claim.id, v.verdict, v.ours)
        assert v.reason, v.claim.id
        if v.claim.kind != "conjunction":
            assert "needs" in v.needs or "not decidable" in v.needs, (v.claim.id, v.needs)


def test_the_report_of_any_sweep_groups_it(store, tmp_path):
    uri, ids = store
    out = tmp_path / "r"
    assert main(["--uri", uri, "--out", str(out), "--no-mlflow"]) == 0
    page = (out / "index.html").read_text()
    assert page.count("no preset · gridworld offline γ=0.95") >= 2 and OTHER_CODE[:12] in page
    assert "pairing error" in page and "0000000000000000" in page
    assert page.index("id='verdict-table'") < page.index("id='not-run'")


def test_every_in_page_link_of_the_page_has_its_target(store):
    """A verdict row links its group's section, which exists; a conjunction's row (no group
    section) links nothing (issue 34: `#g-conj:...` had no target)."""
    import re

    from tdrg.report import html

    uri, _ = store
    s = query.load(uri)
    gs = as_preset(groups.groups(s))
    vs, _, _, fam = verdicts.all_verdicts(s, claims.load(), gs)
    meta = {"uri": uri, "filters": "none", "n_counted": 0, "n_diverged": 0, "seed": 0}
    page = html.page(meta, vs, [], [], gs, fam)
    ids = set(re.findall(r"id='([^']+)'", page))
    targets = set(re.findall(r"href='#([^']+)'", page))
    assert targets and targets <= ids, sorted(targets - ids)[:3]
    assert not any(t.startswith("g-conj:") for t in targets)
    assert "scrollIntoView" in page
    # the answer first: the main claims' compact table before the full one
    assert page.index("id='glance'") < page.index("id='verdicts'")
    assert set(html.MAIN_CLAIMS) <= {c.id for c in claims.load()}
