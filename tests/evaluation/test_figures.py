"""The Grid World policy/value figure: marks, arrows, numbers, and a PNG on disk."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from tdrg.envs.gridworld import ARROWS, GridWorld, value_iteration
from tdrg.evaluation.figures import policy_values_figure, save


def texts(fig: Figure) -> list[str]:
    return [t.get_text() for t in fig.axes[0].texts]


def test_figure_marks_arrows_and_values(tmp_path: Path) -> None:
    world = GridWorld()
    v, policy = value_iteration(world, 0.95)
    fig = policy_values_figure(world, v, policy, "V* and the optimal policy")
    assert isinstance(fig, Figure)
    t = texts(fig)
    assert t.count("T") == 3 and t.count("G") == 1 and t.count("S") == 1
    arrows = [s for s in t if s in ARROWS]
    assert arrows == [ARROWS[a] for a in policy[world.nonterminal_states]]
    assert "0.94" in t and "1" in t and "0.729" in t
    assert fig.axes[0].get_title() == "V* and the optimal policy"
    path = save(fig, tmp_path / "sub" / "policy.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_flat_values_and_other_layouts(tmp_path: Path) -> None:
    world = GridWorld(layout=("S..", ".T.", "..G"))
    fig = policy_values_figure(world, np.full(9, -0.2), np.zeros(9, dtype=int), "")
    assert texts(fig).count(ARROWS[0]) == 7
    save(fig, tmp_path / "flat.png")
    with pytest.raises(ValueError):
        policy_values_figure(world, np.zeros(4), np.zeros(9, dtype=int), "")
