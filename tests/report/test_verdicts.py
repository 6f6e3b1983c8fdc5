"""Which runs count: FINISHED and diverged ones, each run key once (the latest)."""

from __future__ import annotations

import pandas as pd

from tdrg.report import groups
from tdrg.report.query import Store


def test_a_rerun_counts_once_and_a_diverged_run_counts() -> None:
    runs = pd.DataFrame(
        {
            "run_id": ["old", "new", "other", "killed", "untagged", "div", "broken"],
            "status": [
                "FINISHED",
                "FINISHED",
                "FINISHED",
                "KILLED",
                "FINISHED",
                "FAILED",
                "FAILED",
            ],
            "start_time": pd.to_datetime([2, 5, 1, 9, 3, 4, 6], unit="s"),
            "tags.tdrg.run_key": ["k1", "k1", "k2", "k1", None, "k3", "k4"],
            "tags.tdrg.status_reason": [None] * 5
            + ["DivergedError: loss is nan at step 9", "OSError: disk full"],
        }
    )
    counted, other = groups.counted(Store("sqlite:///unused.db", runs))
    assert sorted(counted["run_id"]) == ["div", "new", "other", "untagged"]
    assert sorted(other["run_id"]) == ["broken", "killed", "old"]


def test_paired_rows_print_one_sign_convention_td_minus_rg():
    """Issue 34: rows flipped between rg−td and TD−RG; the test itself is unchanged."""
    import numpy as np

    from tdrg.report import claims, verdicts

    by = {c.id: c for c in claims.load()}
    loss, reward = by["rg_lower_loss_gridworld"], by["td_more_reward_gridworld"]
    assert (loss.a, loss.b, loss.direction) == ("rg", "td", "less")
    assert verdicts._paper(loss) == "median TD − RG: greater (SESOI 0.301) on log10"
    assert verdicts._paper(reward) == "median TD − RG: greater (SESOI 0.15)"
    a, b, d = verdicts._shown_order(loss, np.array([-9.0, -8.0]), np.array([-5.0, -4.0]))
    assert (a, b) == ("td", "rg") and d.tolist() == [4.0, 4.0]  # TD's loss above RG's


def test_a_trend_on_a_change_quantity_reads_it_as_it_is():
    """rg_goal_falls_gridworld names V_goal_trend, already a late-minus-early change: its
    runs are counted (a paper-scale smoke check found n = 0: it read V_goal_trend_trend)."""
    import pandas as pd

    from tdrg.report import claims, verdicts

    c = next(c for c in claims.load() if c.id == "rg_goal_falls_gridworld")
    q = pd.DataFrame(
        {"V_goal_trend": [-0.5, -0.4, 0.1], "goal_reached": [0.0, 0.0, 1.0]},
        index=["a", "b", "c"],
    )
    runs = pd.DataFrame({"run_id": ["a", "b", "c"], "tags.tdrg.method": ["rg"] * 3})
    v = verdicts.Verdict(c, "g", verdicts.INCONCLUSIVE, "", "")
    row = verdicts._Row(c, runs, q, set(), v, [])
    x, _, _ = verdicts._measured(row)
    assert sorted(x.tolist()) == [-0.5, -0.4]  # the RG runs that miss the goal


def test_the_claims_beyond_the_paper_are_tallied_apart_from_the_papers() -> None:
    """Issue 32: the page's tallies count the paper's claims (figures F*) and the textbook
    counterpoints (B*) apart; a beyond claim's verdict is never added to the paper's."""
    from tdrg.report import claims, html, stats, verdicts

    by = {c.id: c for c in claims.load()}
    rows = [
        verdicts.Verdict(by["rg_lower_loss_gridworld"], "g", stats.REPRODUCED, "", ""),
        verdicts.Verdict(by["td_loss_gridworld"], "g", stats.INCONCLUSIVE, "", ""),
        verdicts.Verdict(by["baird_rg_loss_falls"], "b", stats.REPRODUCED, "", ""),
    ]
    text = html.split_tally(rows)
    paper, beyond = text.split(" · ")
    assert paper.startswith("the paper's claims") and beyond.startswith("beyond the paper")
    assert "inconclusive: 1" in paper and "reproduced: 1" in paper
    assert "reproduced: 1" in beyond and "inconclusive" not in beyond
    assert " · " not in html.split_tally(rows[:2])  # no beyond rows: one tally


def test_a_conjunction_row_carries_its_parts_scale() -> None:
    """Its parts judged at paper scale: the conjunction's row says paper, not a default."""
    from tdrg.report import claims, stats, verdicts

    cs = {c.id: c for c in claims.load()}
    conj = next(c for c in cs.values() if c.kind == "conjunction")
    parts = []
    for i in conj.of:
        v = verdicts.Verdict(cs[i], "g", stats.REPRODUCED, "", "", group_key=i, version="c0")
        v.decision = stats.Decision(stats.REPRODUCED, p_reproduce=0.001, p_contradict=1.0)
        v.scale, v.p_holm, v.p_holm_rep = "paper", 1.0, 0.001
        parts.append(v)
    (row,) = verdicts.conjunctions(conj, parts)
    assert row.scale == "paper" and row.verdict == stats.REPRODUCED
    parts[0].scale = "quick"
    (row,) = verdicts.conjunctions(conj, parts)
    assert row.scale == "paper + quick"
