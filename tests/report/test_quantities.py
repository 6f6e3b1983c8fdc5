"""Per-run quantities the new Grid World claims read: the goal's change over training and
whether every state's value rose early (hand-made histories where the answer is known)."""

from __future__ import annotations

import math

import numpy as np

from tdrg.report.quantities import halves, rise_early


def test_every_value_rising_early_is_one_and_one_falling_cell_is_zero() -> None:
    steps = np.arange(0, 1001, 50)
    rising = np.outer(steps / 1000, [1.0, 2.0, 0.5])  # every cell up from step 0
    assert rise_early(steps, rising) == 1.0
    one_falls = rising.copy()
    one_falls[:, 1] = -steps / 1000  # a cell that falls from the start
    assert rise_early(steps, one_falls) == 0.0
    late = rising.copy()
    late[:4] = 0.0  # flat until past a tenth (step 150 > 100): not a rise "initially"
    assert rise_early(steps, late) == 0.0
    assert math.isnan(rise_early(steps[:2], rising[:2]))


def test_the_goals_trend_is_late_minus_early_half() -> None:
    goal = np.linspace(0.0, -1.26, 20)  # the paper's Fig. 4 (g): falls to -1.26
    early, late = halves(goal)
    assert late - early < -0.1  # rg_goal_falls_gridworld's SESOI
