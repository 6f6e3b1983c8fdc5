"""A forked process never uses a database connection its parent opened (SQLite's rule: a
connection must not cross fork()). Sweep workers are forked from the sweep's parent, which
has opened the store: each SQLAlchemy pool (MLflow's stores are cached per URI, and so is
their pool) hands a child a connection of its own instead of one the parent left idle.

SQLAlchemy's recipe for pools across fork ("Using Connection Pools with Multiprocessing"):
a connection records the process that opened it; checked out in another process it is
dropped (not closed: that would release the child's own SQLite locks on the file, POSIX locks
being per process) and the pool connects anew."""

from __future__ import annotations

import os
from typing import Any

_installed_by: int | None = None
"""The process that installed the guard: its pools' older connections (made before the
guard, so without a recorded pid) are its own."""
_inherited: list[Any] = []
"""The parent's connections a child was handed and dropped: kept referenced, never closed."""


def _on_connect(dbapi_connection: Any, record: Any) -> None:
    record.info["pid"] = os.getpid()


def _on_checkout(dbapi_connection: Any, record: Any, proxy: Any) -> None:
    from sqlalchemy import exc

    owner = record.info.get("pid", _installed_by)
    if owner == os.getpid():
        return
    _inherited.append(dbapi_connection)
    record.dbapi_connection = proxy.dbapi_connection = None
    raise exc.DisconnectionError(f"connection of process {owner}, checked out in {os.getpid()}")


def install() -> None:
    """Guard every SQLAlchemy pool of this process and of the processes it forks (call before
    forking; once is enough, again is a no-op)."""
    global _installed_by
    from sqlalchemy import event
    from sqlalchemy.pool import Pool

    if _installed_by is None:
        _installed_by = os.getpid()
        event.listen(Pool, "connect", _on_connect)
        event.listen(Pool, "checkout", _on_checkout)
