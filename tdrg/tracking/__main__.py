"""`python -m tdrg.tracking replay DIR [--uri URI] [--force]`: send spooled runs (replay.py);
`python -m tdrg.tracking postgres start|stop|restart|status|uri --data DIR`: a PostgreSQL
cluster for a tracking server (postgres.py)."""

import sys

from tdrg.tracking import postgres, replay

if __name__ == "__main__":
    if sys.argv[1:2] == ["postgres"]:
        raise SystemExit(postgres.main(sys.argv[2:]))
    raise SystemExit(replay.main())
