"""A forked child never uses a pooled SQLite connection its parent opened (sweep workers are
forked from a parent that has opened the store)."""

from __future__ import annotations

import os
from pathlib import Path

from sqlalchemy import create_engine

from tdrg.tracking import fork_safe


def test_a_forked_child_gets_its_own_connection_and_the_parents_stays_open(
    tmp_path: Path,
) -> None:
    engine = create_engine(f"sqlite:///{tmp_path / 'x.db'}")
    with engine.connect() as c:  # made before the guard: the installing process's own
        c.exec_driver_sql("create table t (x int)")
        c.commit()
        before = id(c.connection.dbapi_connection)
    fork_safe.install()
    with engine.connect() as c:
        assert id(c.connection.dbapi_connection) == before  # the pool keeps its connection
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            with engine.connect() as c:
                c.exec_driver_sql("insert into t values (1)")
                c.commit()
                mine = id(c.connection.dbapi_connection) != before
            os.write(w, b"own" if mine else b"inherited")
        finally:
            os._exit(0)
    os.close(w)
    _, status = os.waitpid(pid, 0)
    with os.fdopen(r, "rb") as f:
        assert f.read() == b"own" and status == 0
    with engine.connect() as c:  # the parent's connection was neither closed nor disturbed
        assert id(c.connection.dbapi_connection) == before
        assert c.exec_driver_sql("select count(*) from t").scalar() == 1
