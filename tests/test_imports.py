"""Every module of the package imports (a broken import in a rarely run module fails fast)."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

import tdrg

MODULES = sorted(m.name for m in pkgutil.walk_packages(tdrg.__path__, "tdrg."))


def test_the_walk_finds_the_package() -> None:
    assert {"tdrg.run.job", "tdrg.training.loop", "tdrg.report.stats"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_module_imports(name: str) -> None:
    assert importlib.import_module(name).__name__ == name
