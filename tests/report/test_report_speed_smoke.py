"""benchmarks/report_speed.py still runs (a tiny synthetic store; speed is not tested)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_report_speed_smoke(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "report_speed.py"),
            "--runs",
            "10",
            "--points",
            "3",
            "--store",
            str(tmp_path / "s"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "runs 10" in out.stdout and "whole report" in out.stdout
    assert (tmp_path / "s" / "report" / "index.html").exists()
