"""What a command hands the processes it starts (sweep workers, a cluster launcher's jobs):
one environment variable, `TDRG_SWEEP`, holding a JSON object, inherited as environments are.

Its keys: `id` (the sweep's tdrg.sweep tag), `parent_run` (its MLflow parent run), `cli_pid`
(the command's first process), `store_uri`, `output_root` (where a signal's last line looks
for spools), `jobs` and `start` (the sweep's size and start time, for the progress lines).
"""

from __future__ import annotations

import json
import os
from typing import Any

VAR = "TDRG_SWEEP"
KEYS = frozenset({"id", "parent_run", "cli_pid", "store_uri", "output_root", "jobs", "start"})


def read() -> dict[str, Any]:
    """The whole record ({} where unset or not a JSON object)."""
    try:
        got = json.loads(os.environ.get(VAR) or "{}")
    except ValueError:
        return {}
    return got if isinstance(got, dict) else {}


def get(key: str, default: Any = None) -> Any:
    """One value of the record (`default` where it has none)."""
    if key not in KEYS:
        raise KeyError(f"{key!r} is not a key of {VAR} ({', '.join(sorted(KEYS))})")
    value = read().get(key)
    return default if value is None else value


def put(**values: Any) -> None:
    """Set these keys of the record in this process's environment, for the processes it starts."""
    unknown = sorted(set(values) - KEYS)
    if unknown:
        raise KeyError(f"{unknown[0]!r} is not a key of {VAR} ({', '.join(sorted(KEYS))})")
    os.environ[VAR] = json.dumps({**read(), **values}, sort_keys=True)
