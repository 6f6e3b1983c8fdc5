"""Shared fixtures: a private dataset cache for the whole session, tmp MLflow stores."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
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


@pytest.fixture(scope="session")
def postgres_uri() -> Iterator[str]:
    """A real PostgreSQL cluster of the project's own (tdrg/tracking/postgres.py) for the
    session's tests, on a free port; its database is shared, so tests name their experiments
    apart. Skipped where PostgreSQL is not installed."""
    from tdrg.tracking import postgres
    from tdrg.tracking.serve import free_port

    if not postgres.installed():
        pytest.skip(f"PostgreSQL is not installed: {postgres.INSTALL}")
    root = Path(tempfile.mkdtemp(prefix="tdrg-pg-", dir="/tmp"))  # reachable by `postgres`
    root.chmod(0o755)
    cluster = postgres.Cluster(root / "data", free_port())
    cluster.start()
    try:
        yield cluster.uri
    finally:
        cluster.stop()
        shutil.rmtree(root, ignore_errors=True)


@pytest.fixture(params=["sqlite", "postgres"])
def store_uri(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """A real store of each kind a lab uses: a SQLite file, a PostgreSQL database."""
    if request.param == "postgres":
        return request.getfixturevalue("postgres_uri")
    return f"sqlite:///{tmp_path / 'mlruns' / 'mlflow.db'}"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Slow tests first (in their own order): handed out one at a time (`make test` passes
    `--maxschedchunk 1`), the longest go first and the suite's last minutes are short tests
    that keep both workers busy, instead of one long test that leaves the other idle."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
