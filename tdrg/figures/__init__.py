"""Figures of the report, drawn off-screen (Agg) and returned as matplotlib Figures."""
