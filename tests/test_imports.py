"""Every module of the package imports (a broken import in a rarely run module fails fast)."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

import tdrg

MODULES = sorted(m.name for m in pkgutil.walk_packages(tdrg.__path__, "tdrg."))


@pytest.mark.parametrize("name", MODULES)
def test_module_imports(name: str) -> None:
    importlib.import_module(name)
