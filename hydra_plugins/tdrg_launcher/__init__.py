"""tdrg's Hydra launcher plugin (see tdrg_launcher.py)."""
