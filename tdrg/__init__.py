"""tdrg: Temporal Difference vs Residual Gradient training of deep Q-networks."""

__version__ = "0.1.0"
