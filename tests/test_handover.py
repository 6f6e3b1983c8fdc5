"""The one environment variable a command hands its workers: a JSON record of known keys."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tdrg import handover


def test_put_merges_into_one_variable_a_child_process_inherits(monkeypatch) -> None:
    monkeypatch.delenv(handover.VAR, raising=False)
    assert handover.get("id") is None and handover.get("jobs", 0) == 0
    handover.put(id="sweep-1", jobs=4)
    handover.put(parent_run="abc")
    assert json.loads(os.environ[handover.VAR]) == {"id": "sweep-1", "jobs": 4, "parent_run": "abc"}
    child = subprocess.run(
        [sys.executable, "-c", "from tdrg import handover; print(handover.read())"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert child.stdout.strip() == str({"id": "sweep-1", "jobs": 4, "parent_run": "abc"})


def test_unknown_keys_and_a_mangled_variable(monkeypatch) -> None:
    with pytest.raises(KeyError, match="'sweep_id' is not a key of TDRG_SWEEP"):
        handover.put(sweep_id="x")
    with pytest.raises(KeyError, match="'pid' is not a key"):
        handover.get("pid")
    for bad in ("not json", "[1, 2]", ""):
        monkeypatch.setenv(handover.VAR, bad)
        assert handover.read() == {} and handover.get("cli_pid", 7) == 7


def test_no_other_tdrg_variable_carries_sweep_state() -> None:
    """Every os.environ write in the package goes through handover (the cache and heartbeat
    variables are the user's settings, read only)."""
    from pathlib import Path

    root = Path(handover.__file__).parent
    writers = [
        f"{p.relative_to(root)}:{i}"
        for p in sorted(root.rglob("*.py"))
        if p.name != "handover.py"
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if "os.environ[" in line and "] =" in line
    ]
    assert writers == [], writers
