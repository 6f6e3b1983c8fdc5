"""The experiments beyond the paper (Baird's star, the stochastic Grid World, target networks):
their names, which the report matches groups against beside the paper's (tdrg/catalog.py)."""

from __future__ import annotations

from tdrg.catalog import BEYOND_EXPERIMENTS

__all__ = ["BEYOND_EXPERIMENTS"]
