"""A store that breaks under a run is named by its cause (tdrg/tracking/store_setup.py
`store_cause`): SQLite's own error, found in the chain SQLAlchemy and MLflow wrap it in."""

from __future__ import annotations

import sqlite3
import subprocess
from pathlib import Path

import pytest
import sqlalchemy

from tdrg.tracking.store_setup import sqlite_error, store_cause


def _through_sqlalchemy(db: Path, sql: str, mode: str = "rw") -> BaseException:
    """The error SQLAlchemy raises for `sql` on `db` (as MLflow's store gets it), re-raised
    the way MLflow does: a new exception whose context is SQLAlchemy's."""
    engine = sqlalchemy.create_engine(
        "sqlite://", creator=lambda: sqlite3.connect(f"file:{db}?mode={mode}", uri=True)
    )
    try:
        try:
            with engine.begin() as con:
                con.exec_driver_sql(sql)
        except sqlalchemy.exc.SQLAlchemyError:
            raise RuntimeError("(raised as a result of Query-invoked autoflush; ...)")  # noqa: B904
    except RuntimeError as e:
        return e
    finally:
        engine.dispose()
    raise AssertionError("no error")


def _db(path: Path) -> Path:
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE t (x BLOB)")
    con.commit()
    con.close()
    return path


def test_read_only_database(tmp_path: Path) -> None:
    e = _through_sqlalchemy(_db(tmp_path / "a.db"), "INSERT INTO t VALUES (1)", mode="ro")
    assert sqlite_error(e) is not None
    assert store_cause(e).startswith("the database is read-only")


def test_overwritten_database(tmp_path: Path) -> None:
    db = _db(tmp_path / "a.db")
    db.write_bytes(b"not a database any more " * 400)
    e = _through_sqlalchemy(db, "INSERT INTO t VALUES (1)")
    assert store_cause(e) == "the database was overwritten (file is not a database)"


def test_deleted_database(tmp_path: Path) -> None:
    db = _db(tmp_path / "a.db")
    db.unlink()
    e = _through_sqlalchemy(db, "INSERT INTO t VALUES (1)", mode="rwc")  # a new empty one
    assert store_cause(e) == "the database was deleted or replaced (no such table: t)"


def test_full_disk(tmp_path: Path) -> None:
    mnt = tmp_path / "small"
    mnt.mkdir()
    out = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)])
    if out.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    try:
        db = _db(mnt / "a.db")
        e = _through_sqlalchemy(db, "INSERT INTO t VALUES (zeroblob(1000000))")
        assert store_cause(e).startswith("the disk is full")
    finally:
        subprocess.run(["umount", str(mnt)])


def test_not_a_store_failure_is_said_as_it_is() -> None:
    e = ValueError("bad value\nmore")
    assert sqlite_error(e) is None and store_cause(e) == "bad value"


def test_a_database_deleted_while_open_is_said_so(tmp_path: Path) -> None:
    """SQLite calls a write to a database unlinked under an open connection "readonly"
    (SQLITE_READONLY_DBMOVED): said as what happened, not as a read-only file."""
    db = _db(tmp_path / "a.db")
    con = sqlite3.connect(db)
    con.execute("SELECT * FROM t").fetchall()
    db.unlink()
    with pytest.raises(sqlite3.OperationalError) as e:
        con.execute("INSERT INTO t VALUES (1)")
        con.commit()
    con.close()
    assert store_cause(e.value) == (
        "the database was deleted or moved while open (attempt to write a readonly database)"
    )
