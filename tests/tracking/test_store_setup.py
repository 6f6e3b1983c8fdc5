"""A fresh SQLite store: MLflow's migrations once per machine, then copies of the empty store."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tdrg.tracking import store_setup


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    d = tmp_path / "cache"
    monkeypatch.setenv("TDRG_CACHE_DIR", str(d))
    return d


def _default_experiment(db: Path) -> tuple[str, int]:
    with sqlite3.connect(db) as con:
        row = con.execute(
            "SELECT artifact_location, creation_time FROM experiments WHERE experiment_id = 0"
        ).fetchone()
    return row[0], row[1]


def _fresh(where: Path) -> Path:
    where.mkdir(parents=True)
    db = where / "mlflow.db"
    store_setup.prepare_sqlite(db, f"sqlite:///{db}")
    return db


def test_the_first_store_is_migrated_and_kept_the_next_is_a_copy_homed_here(
    cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    first = _fresh(tmp_path / "a")
    (template,) = (cache / "empty-store").glob("mlflow-*.db")
    assert store_setup._count(template, "alembic_version") == 1
    assert _default_experiment(first)[0] == str(tmp_path / "mlruns" / "0")

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    calls: list[Path] = []
    monkeypatch.setattr(store_setup, "_migrate", calls.append)  # a copy must not migrate
    second = _fresh(tmp_path / "b")
    assert calls == []
    home, created = _default_experiment(second)
    assert home == str(elsewhere / "mlruns" / "0")  # where MLflow would home it from here
    assert created >= _default_experiment(first)[1]
    client = MlflowClient(f"sqlite:///{second}")  # MLflow takes the copy as its own store
    exp = client.create_experiment("x", artifact_location=str(tmp_path / "art"))
    run = client.create_run(exp)
    client.log_metric(run.info.run_id, "m", 1.0)
    assert client.get_run(run.info.run_id).data.metrics == {"m": 1.0}


@pytest.mark.parametrize("damage", [b"", b"not a database " * 100])
def test_a_damaged_cached_store_is_ignored_and_built_again(
    cache: Path, tmp_path: Path, damage: bytes
) -> None:
    _fresh(tmp_path / "a")
    (template,) = (cache / "empty-store").glob("mlflow-*.db")
    template.write_bytes(damage)
    db = _fresh(tmp_path / "b")
    assert store_setup._count(db, "alembic_version") == 1
    assert store_setup._count(template, "alembic_version") == 1  # rebuilt in the cache


def test_an_unwritable_cache_still_gives_a_store(tmp_path: Path, monkeypatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder should be")
    monkeypatch.setenv("TDRG_CACHE_DIR", str(blocker))
    db = _fresh(tmp_path / "a")
    assert store_setup._count(db, "alembic_version") == 1
