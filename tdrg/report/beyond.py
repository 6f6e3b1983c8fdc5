"""The experiments beyond the paper (Baird's star, the stochastic Grid World, target networks):
their names, which the report matches groups against beside the paper's (tdrg.paper)."""

from __future__ import annotations

BEYOND_EXPERIMENTS = (
    "baird",
    "baird_residual",
    "baird_mlp",
    "target_network",
    "gridworld_slip",
    "gridworld_slip_p02",
    "gridworld_slip_p03",
)
"""conf/experiment/ presets that are not the paper's, in the order the report draws them."""
