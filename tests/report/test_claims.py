"""conf/claims.yaml: every claim loads and is complete; a bad file is one line, not a traceback;
`--plan` needs no store."""

from __future__ import annotations

from pathlib import Path

import pytest

from tdrg.report import claims
from tdrg.report.__main__ import main

GOOD = """claims:
  - id: x
    experiment: td_vs_rg_gridworld
    figure: F4
    text: "about 1e-9"
    kind: value
    metric: final_loss
    method: rg
    paper: 1.0e-9
    scale: log10
    log_tol: 1.0
"""


def test_every_claim_loads_with_its_sentence_and_the_thesis_comes_first():
    cs = claims.load()
    assert cs[0].id == "central_thesis_gridworld" and cs[0].kind == "joint"  # per pair
    ids = {c.id for c in cs}
    for need in (
        "rg_more_bad_gridworld",
        "td_outperforms_all_four",
        "td_more_robust_acrobot",
        "rg_then_td_reaches_goal",
        "td_good_regime_cartpole",
        "td_vpt_gamma08",
        "td_vo_online_cartpole",
        "bsg_goal_lowest",
    ):
        assert need in ids
    by = {c.id: c for c in cs}
    assert by["td_vo_gamma08"].paper == 5.0
    assert by["rg_values_at_threshold_gridworld"].given == "goal_reached == 0"
    assert by["rg_at_threshold_gamma085"].given == "goal_reached == 0"
    for cid in ("rg_values_at_threshold_gridworld", "rg_at_threshold_gamma085"):  # every state
        assert "V_nonterminal_min" in by[cid].condition and "V_nonterminal_max" in by[cid].condition
    for cid in ("td_vpt_cartpole", "td_vo_cartpole"):  # "all the models ... around X": each one
        assert by[cid].kind == "all", cid
    assert "V_O" in by["rg_online_cartpole"].condition
    for c in cs:
        if c.kind == "value":
            assert (c.log_tol if c.scale == "log10" else c.tol) > 0, c.id


@pytest.mark.parametrize(
    "text, says",
    [
        (GOOD.replace("kind: value", "kind: valu"), "kind 'valu' is not one of"),
        (GOOD.replace("    method: rg\n", "    method: rg\n    tolerance: 1\n"), "unknown field"),
        (GOOD.replace("    log_tol: 1.0\n", ""), "needs log_tol"),
        (GOOD.replace('text: "about 1e-9"', 'text: "about 1e-9'), "YAML syntax error"),
        ("claims: 3\n", "top-level `claims:` list"),
    ],
)
def test_a_bad_claims_file_is_one_line(tmp_path: Path, text: str, says: str, monkeypatch, capsys):
    f = tmp_path / "claims.yaml"
    f.write_text(text)
    with pytest.raises(claims.ClaimsError) as e:
        claims.load(f)
    assert says in str(e.value) and "\n" not in str(e.value)
    monkeypatch.setattr(claims, "CLAIMS_FILE", f)
    assert main(["--plan"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0] and "Traceback" not in err[0]


def test_the_good_file_loads(tmp_path: Path):
    f = tmp_path / "claims.yaml"
    f.write_text(GOOD)
    assert [c.id for c in claims.load(f)] == ["x"]


def test_plan_needs_no_store(capsys):
    assert main(["--plan", "--uri", "sqlite:////nonexistent/none.db"]) == 0
    out = capsys.readouterr().out
    for c in claims.load():
        assert c.id in out
    assert "14 runs" in out  # an all-or-none claim with no exception decides at 14
