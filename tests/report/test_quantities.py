"""Per-run quantities the new Grid World claims read: the goal's change over training and
whether every state's value rose early (hand-made histories where the answer is known)."""

from __future__ import annotations

import math

import numpy as np

from tdrg.envs.gridworld import DEFAULT_LAYOUT, parse_layout
from tdrg.report.quantities import halves, monotone_share, rise_early, spike_early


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


def test_monotone_share_counts_the_cells_with_a_rising_path_to_the_goal() -> None:
    """The paper's map (rows '.....', '.....', 'STTTG'): values that rise towards the goal give
    every non-terminal cell its path; the bad regime's flat -0.2 gives only the goal's
    neighbours (pre-terminal cells, paths of length zero)."""
    lay = parse_layout(DEFAULT_LAYOUT)
    steps = {lay.index(2, 4): 0}  # moves to the goal around the traps, breadth first
    todo = [lay.index(2, 4)]
    while todo:
        r, c = lay.coords(todo.pop(0))
        for n in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            i = lay.index(*n)
            inside = 0 <= n[0] < lay.height and 0 <= n[1] < lay.width
            if inside and i not in lay.traps and i not in steps:
                steps[i] = steps[lay.index(r, c)] + 1
                todo.append(i)
    closer = np.array([-float(steps.get(i, 99)) for i in range(lay.n_cells)])  # V* rises so
    assert monotone_share(closer, lay) == 1.0
    flat = np.full(lay.n_cells, -0.2)
    pre_terminal = [lay.index(1, 4)]  # above the goal; (2, 3) is a trap
    assert monotone_share(flat, lay) == len(pre_terminal) / len(lay.nonterminal)
    peak = closer.copy()
    peak[lay.index(0, 0)] = 10.0  # a far corner above every neighbour: no rising way out
    assert monotone_share(peak, lay) == 1.0 - 1 / len(lay.nonterminal)
    pit = closer.copy()
    pit[lay.index(0, 0)] = -10.0  # a pit off every other cell's way: it rises out
    assert monotone_share(pit, lay) == 1.0
    pit[lay.index(1, 3)] = -10.0  # a pit on the corridor: the cells behind it have no way
    assert monotone_share(pit, lay) == 7 / len(lay.nonterminal)


def test_an_early_impulse_stands_above_both_ends_and_a_rise_to_stay_does_not() -> None:
    steps = np.arange(0, 30001, 300)
    rise = np.minimum(steps / 3000, 1.0) * 0.7 - 0.2  # from -0.2 up to 0.5, and stays
    assert spike_early(steps, rise) == 0.0  # its early peak is its last value
    impulse = rise.copy()
    impulse[3] = 1.5  # at step 900, inside the first tenth
    assert spike_early(steps, impulse) == 1.0
    late = rise.copy()
    late[50] = 1.5  # at step 15000: not "at the beginning"
    assert spike_early(steps, late) == 0.0
    assert math.isnan(spike_early(steps[:2], rise[:2]))
