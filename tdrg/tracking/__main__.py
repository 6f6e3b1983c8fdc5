"""`python -m tdrg.tracking replay DIR [--uri URI] [--force]`: send spooled runs (replay.py)."""

from tdrg.tracking.replay import main

if __name__ == "__main__":
    raise SystemExit(main())
