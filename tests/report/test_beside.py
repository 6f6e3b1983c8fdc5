"""Two studies' verdicts of the claims they share, side by side."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from tdrg.report import beside

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"


def test_the_grid_world_claims_at_quick_scale_beside_the_papers_scale() -> None:
    text = beside.table(RESULTS / "qc-2", RESULTS / "gw-paper-1")
    lines = text.splitlines()
    assert lines[0] == "| claim | qc-2 (quick scale) | gw-paper-1 (paper scale) |"
    qc2 = {r["claim"]: r for r in json.loads((RESULTS / "qc-2" / "verdicts.json").read_text())}
    gw = json.loads((RESULTS / "gw-paper-1" / "verdicts.json").read_text())
    shared = list(dict.fromkeys(r["claim"] for r in gw if r["claim"] in qc2))
    assert [ln.split("|")[1].strip(" `") for ln in lines[2:]] == shared  # gw-paper-1's order
    row = next(ln for ln in lines if ln.startswith("| `central_thesis_gridworld` |"))
    assert f"**{qc2['central_thesis_gridworld']['verdict']}**: 12/14 pairs" in row
    assert "td_more_reward_cartpole`" not in text  # judged by qc-2 alone


def test_studies_with_no_claim_in_common_are_one_line(tmp_path: Path, capsys) -> None:
    other = tmp_path / "other"
    shutil.copytree(RESULTS / "bq-1", other)
    assert beside.main([str(other), str(RESULTS / "gw-paper-1")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tdrg.report.beside: bq-1 and gw-paper-1 judged no claim in common")
    assert (
        beside.main(
            [str(RESULTS / "qc-2"), str(RESULTS / "gw-paper-1"), "--out", str(tmp_path / "t.md")]
        )
        == 0
    )
    assert (tmp_path / "t.md").read_text() == beside.table(RESULTS / "qc-2", RESULTS / "gw-paper-1")
