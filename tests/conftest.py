"""Shared fixtures: a private dataset cache for the whole session, tmp MLflow stores."""

from __future__ import annotations

import os
from pathlib import Path

import pytest


@pytest.fixture(scope="session", autouse=True)
def _dataset_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Keep test datasets out of the user's cache; subprocesses inherit it via the env."""
    d = tmp_path_factory.mktemp("dataset-cache")
    os.environ["TDRG_CACHE_DIR"] = str(d)
    return d


@pytest.fixture
def sqlite_uri(tmp_path: Path) -> str:
    return f"sqlite:///{tmp_path / 'mlruns' / 'mlflow.db'}"
