"""`python -m tdrg.tracking replay DIR [--uri URI] [--force]`: send spooled runs (replay.py)."""

from tdrg.tracking.replay import main

raise SystemExit(main())
