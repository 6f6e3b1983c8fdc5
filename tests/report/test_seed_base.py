"""Held-out seeds and scales: a preset swept from `experiment.seed_base`, runs of two seed bases
kept apart (pooled only when asked), every claim judged at every scale (no per-claim budget
flag), and a scale's own tuning read as "calibrated". The real CLI at toy sizes."""

from __future__ import annotations

import dataclasses
import math

import pytest

from tdrg import paper
from tdrg.report import claims, groups, query, stats, verdicts
from tdrg.report.stats import CALIBRATED

from . import tiny_store


def test_seed_base_shifts_every_preset_sweep() -> None:
    for name in paper.EXPERIMENTS:
        p = paper.plan(name, "quick", ["experiment.seed_base=1000"])
        assert p.cfg.experiment.seed_base == 1000
        assert paper.seed_range(p.cfg, "quick") == (
            f"seeds 1000-{1000 + p.cfg.experiment.trials['quick'] - 1}"
        )
        assert p.cfg.seed == 1000  # the first job's seed is the base


def test_a_tuned_preset_defaults_past_its_tuning_seeds() -> None:
    p = paper.plan("td_vs_rg_mountaincar", "quick", [])
    lo, hi = (int(x) for x in p.cfg.experiment.tuned_seeds.split("-"))
    assert p.cfg.experiment.seed_base > hi >= lo


def test_every_quick_count_says_why() -> None:
    for name in paper.EXPERIMENTS:
        cfg = paper.plan(name, "quick", []).cfg
        assert cfg.experiment.trials_reason, name
        assert str(cfg.experiment.trials["quick"]) in cfg.experiment.trials_reason, name


def test_a_negative_seed_base_is_refused(capsys) -> None:
    assert paper.main(["--seed-base", "-3", "--estimate"]) == 2
    assert "--seed-base must be non-negative" in capsys.readouterr().err


def test_no_claim_carries_a_budget_flag(tmp_path) -> None:
    """Issue 32 finding 1: whether a scale compares with the paper is the group's, never the
    claim's; a `budget:` field is refused as unknown (c68ca8a had 12 of them)."""
    assert "budget" not in claims.FIELDS
    text = claims.CLAIMS_FILE.read_text().replace(
        "    kind: value\n", "    kind: value\n    budget: paper\n", 1
    )
    bad = tmp_path / "claims.yaml"
    bad.write_text(text)
    with pytest.raises(claims.ClaimsError, match="unknown field 'budget'"):
        claims.load(bad)


def test_the_calibrated_claims_are_the_mid_tuning_targets(tmp_path) -> None:
    cal = claims.calibrated()
    assert cal == {"mid": ("td_loss_cartpole", "td_vo_cartpole")}
    bad = tmp_path / "claims.yaml"
    bad.write_text(claims.CLAIMS_FILE.read_text().replace("td_vo_cartpole]", "td_vo_nowhere]", 1))
    with pytest.raises(claims.ClaimsError, match="calibrated.mid: unknown claim td_vo_nowhere"):
        claims.load(bad)


@pytest.mark.slow
def test_two_seed_bases_are_two_groups_unless_pooled(tmp_path) -> None:
    root = tmp_path / "store"
    args = ["experiment.trials.quick=2"]
    tiny_store.build(root, {"td_vs_rg_gridworld": args})
    uri = tiny_store.build(
        root,
        {"td_vs_rg_gridworld": [*args, "experiment.seed_base=1000"]},
        sweep_dir=root / "multirun" / "held-out",
    )
    s = query.load(uri)
    assert sorted(s.runs["params.seed"].astype(int)) == [0, 0, 1, 1, 1000, 1000, 1001, 1001]
    assert set(s.runs["tags.tdrg.seed_base"]) == {"0", "1000"}
    apart = groups.groups(s)
    assert len(apart) == 2
    assert sorted(len(g.runs) for g in apart) == [4, 4]
    labels = sorted(g.label for g in apart)
    assert any("seeds 0-1" in lab for lab in labels)
    assert any("seeds 1000-1001" in lab for lab in labels)
    assert len({g.key for g in apart}) == 2
    assert len({verdicts.version(g) for g in apart}) == 2  # conjunctions stay per seed base
    (pooled,) = groups.groups(s, pool_seeds=True)
    assert len(pooled.runs) == 8
    assert "seeds 0-1, 1000-1001 (seed bases pooled)" in pooled.label
    g = dataclasses.replace(pooled, experiments=["td_vs_rg_gridworld"])
    vs, *_ = verdicts.all_verdicts(
        s, [c for c in claims.load() if c.id == "rg_loss_gridworld"], [g]
    )
    assert vs[0].verdict != CALIBRATED and vs[0].scale == "quick"  # judged at quick scale
    assert vs[0].ours.startswith("log10 mean")


def _group(preset: str, seeds: str) -> groups.Group:
    f = {"scale": "quick", "code": "5ad4066ac989aa", "seeds": seeds, "preset": preset}
    return groups.Group(key=preset + seeds, label="", runs=None, fields=f, experiments=[preset])


def test_parts_on_their_presets_default_seeds_share_a_version() -> None:
    gw, mc = "td_vs_rg_gridworld", "td_vs_rg_mountaincar"
    assert groups.preset_seed_base(gw) == "0" and groups.preset_seed_base(mc) == "10"
    default = {verdicts.version(_group(gw, "0")), verdicts.version(_group(mc, "10"))}
    held = {verdicts.version(_group(gw, "1000")), verdicts.version(_group(mc, "1000"))}
    assert len(default) == 1 and len(held) == 1 and default != held
    assert held == {"quick scale · 5ad4066ac989 · seed base 1000"}
    # Grid World from Mountain Car's default base is held out: not Grid World's default seeds
    assert verdicts.version(_group(gw, "10")) not in default


def _row(claim_id: str, g: groups.Group, verdict: str) -> verdicts.Verdict:
    c = next(c for c in claims.load() if c.id == claim_id)
    v = verdicts.Verdict(c, g.label, verdict, "", "", version=verdicts.version(g))
    v.aliases = verdicts.versions(g)[1:]
    v.decision = stats.Decision(verdict, p_reproduce=0.001, p_contradict=0.9)
    v.p_holm = 0.9
    return v


def test_a_seed_base_equal_to_one_presets_default_still_combines_its_parts() -> None:
    """`--seed-base 10`: Mountain Car's and Cart Pole's runs from 10 are their default runs (the
    same seeds), so a conjunction at 'seed base 10' takes them beside Grid World's and
    Acrobot's from 10."""
    conj = next(c for c in claims.load() if c.id == "td_outperforms_all_four")
    assert groups.preset_seed_base("td_vs_rg_mountaincar") == "10"
    parts = {
        "td_more_reward_gridworld": "td_vs_rg_gridworld",
        "td_more_reward_cartpole": "td_vs_rg_cartpole",
        "td_more_reward_mountaincar": "td_vs_rg_mountaincar",
        "td_more_reward_acrobot": "td_vs_rg_acrobot",
    }
    assert set(parts) == set(conj.of)
    rows = [_row(i, _group(p, "10"), stats.REPRODUCED) for i, p in parts.items()]
    held = [v for v in verdicts.conjunctions(conj, rows) if "seed base 10" in v.version]
    assert len(held) == 1
    assert held[0].verdict == stats.REPRODUCED, held[0].reason
    # without the alias, Mountain Car's part would be missing at 'seed base 10'
    assert "seed base 10" not in verdicts.version(_group("td_vs_rg_mountaincar", "10"))


@pytest.mark.slow
def test_mid_cart_pole_judges_every_claim_and_calls_its_tuning_calibrated(tmp_path) -> None:
    uri = tiny_store.build(
        tmp_path / "store", {"td_vs_rg_cartpole": ["scale=mid", "experiment.trials.mid=2"]}
    )
    s = query.load(uri)
    (g,) = groups.groups(s)
    assert g.fields["scale"] == "mid" and "mid scale" in g.label
    g = dataclasses.replace(g, experiments=["td_vs_rg_cartpole"])  # toy sizes: not the preset's
    ids = ("td_loss_cartpole", "td_vo_cartpole", "rg_loss_cartpole")
    vs, *_ = verdicts.all_verdicts(s, [c for c in claims.load() if c.id in ids], [g])
    by_id = {v.claim.id: v for v in vs}
    v = by_id["rg_loss_cartpole"]  # judged at mid like any claim: 2 runs decide nothing
    assert v.verdict == verdicts.INCONCLUSIVE and v.scale == "mid", v.reason
    assert "--declare NAME --scale mid --only td_vs_rg_cartpole --seed-base B --trials" in v.needs
    for i in ("td_loss_cartpole", "td_vo_cartpole"):  # mid was tuned on these
        assert by_id[i].verdict == CALIBRATED, (i, by_id[i].reason)
        would = by_id[i].would  # its test alone, before any family (shown, never tallied)
        assert would in (verdicts.REPRODUCED, verdicts.CONTRADICTED, verdicts.INCONCLUSIVE)
        assert f"would read {would}" in by_id[i].reason
        assert not math.isfinite(by_id[i].p_holm)  # no test of the family
