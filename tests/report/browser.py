"""Headless Chromium for the report's browser tests (Debian's `chromium` package)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ARTIFACTS = Path(__file__).resolve().parents[2] / "report-artifacts"
"""Screenshots the browser tests keep (gitignored)."""


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        msg = (
            "headless Chromium not found: install Debian's `chromium` package "
            "(apt-get install -y chromium; `make install` and .ci/run do it as root)"
        )
        if os.environ.get("TDRG_REQUIRE_BROWSER"):
            pytest.fail(msg)
        pytest.skip(msg)
    return exe


def run(url: str, *flags: str, budget_ms: int = 10000, timeout: int = 90) -> str:
    cmd = [
        chromium(),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--allow-file-access-from-files",
        f"--virtual-time-budget={budget_ms}",
        *flags,
        url,
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return done.stdout


def screenshot(url: str, path: Path, size: str = "1366,2400", budget_ms: int = 10000) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    run(url, f"--screenshot={path}", f"--window-size={size}", budget_ms=budget_ms)
    assert path.exists() and path.stat().st_size > 1000, f"no screenshot of {url}"
    ARTIFACTS.mkdir(exist_ok=True)
    shutil.copy(path, ARTIFACTS / path.name)
    return path


def dom(url: str, budget_ms: int = 10000) -> str:
    return run(url, "--dump-dom", "--window-size=1400,900", budget_ms=budget_ms)
