"""The experiments beyond the paper (Baird's star, the stochastic Grid World, target networks):
their names, which the report matches groups against beside the paper's (tdrg.paper)."""

from __future__ import annotations

BEYOND_EXPERIMENTS = ("baird", "baird_residual", "baird_mlp", "target_network")
"""conf/experiment/ presets that are not the paper's, in the order the report draws them."""
