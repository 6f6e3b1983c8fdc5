"""conf/claims.yaml: every claim loads and is complete; a bad file is one line, not a traceback;
`--plan` needs no store."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tdrg.report import claims
from tdrg.report.__main__ import main

GOOD = """claims:
  - id: x
    experiment: td_vs_rg_gridworld
    figure: F4
    quote: "the loss in Figure \\ref{fig:grid world learned policy} (e) is around $10^{-9}$"
    line: 217
    reading: "about 1e-9"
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
    assert by["td_vo_gamma08"].paper == 4.0  # what the paper observed (finding 10)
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
        (GOOD.replace('reading: "about 1e-9"', 'reading: "about 1e-9'), "YAML syntax error"),
        (GOOD.replace("    line: 217\n", ""), "needs the quote's `line`"),
        (GOOD.replace('    reading: "about 1e-9"\n', ""), "needs its `reading`"),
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
    # an all-or-none claim planned at 5 % exceptions (bound 0.2): 37 runs alone, 84 at 0.05 / 46,
    # the Holm family of a study of its experiment (23 claims, 2 tests each)
    line = next(x for x in out.splitlines() if "td_small_loss_gridworld " in x)
    assert "84 runs" in line and "0.05 / 46" in line


PAPER = [
    Path(__file__).resolve().parents[2] / "shared" / "paper" / "td-vs-rg.tex",
    Path(__file__).resolve().parents[3] / "shared" / "paper" / "td-vs-rg.tex",
]


def _paper_lines() -> list[str]:
    for p in PAPER:
        if p.is_file():
            return p.read_text().split("\n")
    pytest.skip("the paper's td-vs-rg.tex is not in shared/paper")


def test_every_claim_of_the_paper_quotes_it_verbatim_at_its_line():
    """Whitespace aside, each quote is a substring of its line of td-vs-rg.tex; the reading is
    separate (never presented as the paper's words); beyond-the-paper claims keep `text`."""
    lines = _paper_lines()

    def norm(t: str) -> str:
        return " ".join(t.split())

    cs = claims.load()
    paper = [c for c in cs if c.figure.startswith("F")]
    assert len(paper) >= 50
    for c in paper:
        assert c.quote and c.reading and not c.text, c.id
        assert norm(c.quote) in norm(lines[c.line - 1]), (c.id, c.line)
    assert all(c.text and not c.quote for c in cs if c.figure.startswith("B"))


def test_the_mis_read_claims_read_the_paper_as_it_is():
    by = {c.id: c for c in claims.load()}
    assert by["td_vo_gamma08"].paper == 4.0  # "V_O is actually around 4"
    assert "0.066" in by["td_above_threshold_gamma085"].condition  # "larger than 0.066"
    assert "-0.066" not in by["td_above_threshold_gamma085"].condition
    assert "probe_pre_terminal_cartpole" not in by  # one model's description, not a target
    probe = by["probe_terminal_cartpole"]
    assert probe.kind == "typical" and probe.given == "V_pT < threshold"
    for cid in ("rg_then_td_leaves_bad_regime", "rg_then_td_reaches_goal", "rg_then_td_loss_spike"):
        assert by[cid].given == "parent_goal_reached == 0", cid  # the parent RG run was bad
    assert by["rg_more_bad_cartpole"].condition == "V_pT > threshold and V_T > threshold"


def test_a_continued_run_knows_whether_its_parent_reached_the_goal():
    import pandas as pd

    from tdrg.report import quantities
    from tdrg.report.query import Store
    from tdrg.tracking.names import TAG_INIT_RUN, column

    runs = pd.DataFrame(
        {
            "run_id": ["rg_bad", "rg_good", "td_a", "td_b", "td_c"],
            "metrics.goal_reached": [0.0, 1.0, 1.0, 1.0, 0.0],
            "metrics.final_loss": [1e-9, 1e-9, 1e-5, 1e-5, 1e-5],
            column(TAG_INIT_RUN): [None, None, "rg_bad", "rg_good", None],
        }
    )
    s = Store("sqlite:///unused.db", runs)
    q = quantities.per_run(s, runs.iloc[2:]).set_index("run_id")
    assert q.loc["td_a", "parent_goal_reached"] == 0.0
    assert q.loc["td_b", "parent_goal_reached"] == 1.0
    assert np.isnan(q.loc["td_c", "parent_goal_reached"])
