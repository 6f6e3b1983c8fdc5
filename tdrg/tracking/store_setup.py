"""Checks and set-up of a tracking store before MLflow touches it, so a bad store fails in
seconds with one true line, and a fresh SQLite store never exists half-made.

- The URI's scheme must be one MLflow's tracking store knows (not a model-registry message).
- A local SQLite store's folder must be a folder we can write in, and its database a file we
  can write: MLflow would otherwise retry an unopenable database for minutes, or fail only at
  the first write, after the job's run exists.
- A fresh store's schema (MLflow's ~50 migrations, which SQLite runs outside transactions) is
  built in a temporary file next to it and linked into place when complete: a kill during the
  build leaves only the temporary file, never a database that every later command refuses
  (`table _alembic_tmp_... already exists`). A store a killed build of an older tdrg left
  half-made, with no runs in it, is moved aside and built again.
- The migrations take seconds, so the first build on a machine also keeps a copy of the empty
  store in the cache (`$TDRG_CACHE_DIR`, default ~/.cache/tdrg, `empty-store/`), one per MLflow
  version; later fresh stores are copies of it, with the Default experiment re-dated and
  re-homed. A cached copy that is not a complete store is ignored and built again.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import shutil
import sqlite3
import tempfile
import time
from importlib import metadata
from pathlib import Path

from tdrg.tracking.names import TrackingError, error_chain

log = logging.getLogger(__name__)

TMP_PREFIX = ".tdrg-new-"
"""Temporary schema files next to the store: `.tdrg-new-<random>.db`."""
STALE_TMP_SECONDS = 600
"""A temporary schema file older than this belongs to a killed set-up and is removed."""
FALLBACK_SCHEMES = (
    "file",
    "sqlite",
    "postgresql",
    "mysql",
    "mssql",
    "http",
    "https",
    "databricks",
)


def supported_schemes() -> list[str]:
    """The URI schemes MLflow's tracking store accepts (its registry; a fixed list if that
    private registry moves)."""
    try:
        from mlflow.tracking._tracking_service.utils import _tracking_store_registry

        names = [s for s in _tracking_store_registry._registry if s]
        return sorted(names) or list(FALLBACK_SCHEMES)
    except Exception:
        return list(FALLBACK_SCHEMES)


def check_scheme(uri: str) -> None:
    """Refuse a URI whose scheme MLflow cannot track into, naming the ones it can."""
    if "://" not in uri and ":" not in uri.split("/")[0]:
        return  # a plain path: MLflow's file store
    scheme = uri.split(":", 1)[0].split("+", 1)[0].lower()  # postgresql+psycopg2 -> postgresql
    ok = supported_schemes()
    if scheme not in ok:
        raise TrackingError(
            f"tracking.uri {uri!r}: scheme {scheme!r} is not supported; use one of: "
            + ", ".join(f"{s}://" for s in ok)
        )


def _why(e: OSError) -> str:
    return e.strerror or type(e).__name__


def check_writable(db: Path, uri: str) -> None:
    """The store's folder is a folder we can create files in, and its database (if any) a
    regular file we can open for writing. Really tries both: as root, permission bits say
    nothing, but an immutable (`chattr +i`) or read-only-mounted path still refuses."""
    folder = db.parent
    if folder.exists() and not folder.is_dir():
        raise TrackingError(f"tracking store {uri}: {folder} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        why = _why(e)
        raise TrackingError(f"tracking store {uri}: cannot create folder {folder}: {why}") from e
    try:
        fd, probe = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=".probe", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise TrackingError(
            f"tracking store {uri}: cannot write in folder {folder} ({_why(e)}); "
            "SQLite needs it for its journal"
        ) from e
    if db.exists():
        if not db.is_file():
            raise TrackingError(f"tracking store {uri}: {db} is not a file")
        try:
            with open(db, "r+b"):
                pass
        except OSError as e:
            raise TrackingError(f"tracking store {uri}: cannot write {db}: {_why(e)}") from e


def _tables(db: Path) -> set[str]:
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30)
    try:
        return {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    finally:
        con.close()


def _count(db: Path, table: str) -> int:
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30)
    try:
        return int(con.execute(f"SELECT count(*) FROM {table}").fetchone()[0])
    finally:
        con.close()


def _holds_tables(db: Path) -> bool:
    """False for an empty file or an empty database; True otherwise (a file that is no
    database counts as holding something: it is left for MLflow to report)."""
    if db.stat().st_size == 0:
        return False
    try:
        return bool(_tables(db))
    except sqlite3.DatabaseError:
        return True


def _remove_stale(folder: Path) -> None:
    now = time.time()
    for p in folder.glob(f"{TMP_PREFIX}*"):
        with contextlib.suppress(OSError):
            if now - p.stat().st_mtime > STALE_TMP_SECONDS:
                p.unlink()


def _template() -> Path:
    """Where this MLflow version's empty store is cached."""
    cache = Path(os.environ.get("TDRG_CACHE_DIR") or "~/.cache/tdrg").expanduser()
    return cache / "empty-store" / f"mlflow-{metadata.version('mlflow')}.db"


def _from_template(template: Path, path: Path) -> bool:
    """Copy the cached empty store into `path`, its Default experiment dated now and homed
    where MLflow would home it from here; False when there is no usable copy."""
    try:
        if not template.is_file() or not _holds_tables(template):
            return False
        if _count(template, "alembic_version") != 1 or _count(template, "runs") != 0:
            return False
        shutil.copyfile(template, path)
        now = int(time.time() * 1000)
        home = str(Path.cwd() / "mlruns" / "0")  # MLflow's `./mlruns`, resolved, + the id
        with contextlib.closing(sqlite3.connect(path)) as db, db:
            db.execute(
                "UPDATE experiments SET artifact_location = ?, creation_time = ?, "
                "last_update_time = ? WHERE experiment_id = 0",
                (home, now, now),
            )
        return True
    except (OSError, sqlite3.Error):
        return False


def _keep_template(path: Path, template: Path) -> None:
    """Cache the freshly migrated empty store `path` (atomically; best effort)."""
    with contextlib.suppress(OSError):
        template.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=".db", dir=template.parent)
        os.close(fd)
        try:
            shutil.copyfile(path, name)
            os.replace(name, template)
        finally:
            with contextlib.suppress(OSError):
                os.unlink(name)


def _build_schema(path: Path) -> None:
    """MLflow's full schema (and its Default experiment) in the SQLite file `path`: a copy of
    the cached empty store when there is one, else MLflow's migrations (then cached)."""
    template = _template()
    if _from_template(template, path):
        return
    _migrate(path)
    _keep_template(path, template)


def _migrate(path: Path) -> None:
    """MLflow's full schema (and its Default experiment), built by its migrations in `path`."""
    from mlflow.store.tracking import DEFAULT_LOCAL_FILE_AND_ARTIFACT_PATH
    from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

    quiet = [logging.getLogger(n) for n in ("mlflow.store.db.utils", "alembic")]
    levels = [q.level for q in quiet]
    for q in quiet:  # "Creating initial MLflow database tables...": not news to the user
        q.setLevel(logging.WARNING)
    try:
        store = SqlAlchemyStore(f"sqlite:///{path}", DEFAULT_LOCAL_FILE_AND_ARTIFACT_PATH)
    finally:
        for q, level in zip(quiet, levels, strict=True):
            q.setLevel(level)
    store.engine.dispose()  # MLflow's default for a local store, as MlflowClient would pass


def repair_half_made(db: Path, uri: str) -> None:
    """A store whose schema build was killed (leftover `_alembic_tmp_*` tables, or no
    `alembic_version` row): moved aside when it holds no runs; refused in one line otherwise."""
    try:
        tables = _tables(db)
    except sqlite3.DatabaseError:
        return  # not a database at all: MLflow's own message says so, and we leave it be
    if not tables:
        return  # an empty file: a fresh store for SQLite, built below
    leftovers = sorted(t for t in tables if t.startswith("_alembic_tmp_"))
    unversioned = "alembic_version" not in tables or _count(db, "alembic_version") == 0
    if not (leftovers or unversioned):
        return
    runs = _count(db, "runs") if "runs" in tables else 0
    what = f"table {leftovers[0]}" if leftovers else "no schema version"
    if runs:
        raise TrackingError(
            f"tracking store {uri}: {db} is half-migrated ({what}) and holds {runs} runs; "
            "back it up and run `mlflow db upgrade` on it"
        )
    aside = db.with_name(f"{db.name}.half-made-{time.strftime('%Y%m%d-%H%M%S')}")
    with contextlib.suppress(FileNotFoundError):  # another command moved it first
        for suffix in ("-journal", "-wal", "-shm"):  # SQLite pairs these with the db by name
            side = db.with_name(db.name + suffix)
            if side.exists():
                os.replace(side, aside.with_name(aside.name + suffix))
        os.replace(db, aside)
    log.warning("tracking store %s was half-made (%s, no runs): moved to %s", uri, what, aside)


def prepare_sqlite(db: Path, uri: str) -> None:
    """Make `db` a usable SQLite store, or raise TrackingError with one line.

    A fresh store is built next to `db` and linked into place only when complete; when two
    commands build one at once, the first link wins and the other discards its copy, so
    neither writes into a file the other has replaced."""
    check_writable(db, uri)
    folder = db.parent
    _remove_stale(folder)
    if db.exists():
        repair_half_made(db, uri)
    if db.exists() and _holds_tables(db):
        return  # an existing store: MLflow upgrades it in place if it is older
    fd, name = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=".db", dir=folder)
    os.close(fd)
    tmp = Path(name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # as SQLite would create it (mkstemp's is owner-only)
    try:
        _build_schema(tmp)
        if db.exists() and not _holds_tables(db):
            os.replace(tmp, db)  # an empty database is no store: nothing of anyone's is lost
            return
        try:
            os.link(tmp, db)  # atomic, and fails if another command's store is there
        except FileExistsError:
            pass
        except OSError as e:
            if e.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
                raise
            if not db.exists():  # no hard links on this file system
                os.replace(tmp, db)
    except OSError as e:
        raise TrackingError(f"tracking store {uri}: cannot create {db}: {_why(e)}") from e
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


ARTIFACTS = "artifacts"
"""A local store's artifacts live in `<store folder>/artifacts/<experiment>/` (the default
`tracking.artifact_root`, mlruns/artifacts beside mlruns/mlflow.db)."""


def _local(location: str) -> Path | None:
    from urllib.parse import unquote, urlparse

    if location.startswith("file://"):
        return Path(unquote(urlparse(location).path))
    return Path(location) if location.startswith("/") else None


def _foreign(db: Path, old: Path) -> Path | None:
    """Where an experiment's artifacts belong in this store, if its location is another
    store's (`<other folder>/artifacts/<name>`: the store was copied or moved); None when the
    location is this store's own or one the user chose elsewhere."""
    own = (db.parent / ARTIFACTS / old.name).resolve()
    if old.resolve() == own:
        return None
    if old.exists() and old.parent.name != ARTIFACTS:
        return None  # an artifact root of the user's choice that still exists: theirs
    return own


def rehome(db: Path) -> list[tuple[str, str]]:
    """A store that was moved or copied (its folder with mlflow.db and artifacts/): point each
    experiment whose location is another store's folder at `<db folder>/artifacts/<its
    name>`, so new runs write into this store's own folder; where the artifacts were copied
    along, the runs' and logged models' artifact URIs move too (MLflow keeps absolute
    locations: this is what makes a copied `mlruns/` open every artifact). Returns (old, new)
    per experiment."""
    if not db.exists():
        return []
    moved = []
    con = sqlite3.connect(db, timeout=30)
    try:
        rows = con.execute(  # deleted ones (the run-key leases among them) hold no artifacts
            "SELECT experiment_id, artifact_location FROM experiments "
            "WHERE lifecycle_stage != 'deleted'"
        ).fetchall()
        for exp_id, location in rows:
            old = _local(location or "")
            new = _foreign(db, old) if old is not None else None
            if new is None:
                continue
            old_uri, new_uri = location.rstrip("/"), new.as_uri()
            with con:
                con.execute(
                    "UPDATE experiments SET artifact_location = ? WHERE experiment_id = ?",
                    (new_uri, exp_id),
                )
                if new.is_dir() or not old.exists():  # copied along (or nowhere else to read)
                    con.execute(
                        "UPDATE runs SET artifact_uri = ? || substr(artifact_uri, ?) "
                        "WHERE experiment_id = ? AND substr(artifact_uri, 1, ?) = ?",
                        (new_uri, len(old_uri) + 1, exp_id, len(old_uri), old_uri),
                    )
                    con.execute(
                        "UPDATE logged_models SET artifact_location = ? || "
                        "substr(artifact_location, ?) WHERE experiment_id = ? AND "
                        "substr(artifact_location, 1, ?) = ?",
                        (new_uri, len(old_uri) + 1, exp_id, len(old_uri), old_uri),
                    )
            moved.append((old_uri, new_uri))
            log.info("store moved: experiment %s artifacts now at %s", exp_id, new_uri)
    except sqlite3.Error as e:  # a read-only copy: artifacts stay where the store says
        log.warning("store %s not re-homed: %s", db, e)
    finally:
        con.close()
    return moved


STORE_CAUSES = (
    ("database or disk is full", "the disk is full (database or disk is full)"),
    ("readonly database", "the database is read-only (attempt to write a readonly database)"),
    ("no such table", "the database was deleted or replaced ({})"),
    ("file is not a database", "the database was overwritten ({})"),
    ("disk i/o error", "disk I/O error ({})"),
    ("unable to open database", "the database cannot be opened ({})"),
)
"""SQLite's messages for a store that broke under a run, and how they are said."""


DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO)
"""A disk that is full, over quota, read-only or failing: the store's or the spool's fault."""


def store_fault(error: BaseException) -> bool:
    """Whether `error` is the store's or its disk's fault (SQLite's own error, or a full,
    read-only or failing disk under the store or the spool), not the run's: the run is whole up
    to its last checkpoint and resumes once the store is fixed."""
    if sqlite_error(error) is not None:
        return True
    return any(isinstance(e, OSError) and e.errno in DISK_ERRNOS for e in error_chain(error))


def sqlite_error(error: BaseException) -> BaseException | None:
    """SQLite's own error somewhere in `error`'s chain (SQLAlchemy wraps it in its own, and
    MLflow wraps that with SQLAlchemy's hints), or None: not a failure of the database."""
    return next((e for e in error_chain(error) if isinstance(e, sqlite3.Error)), None)


def store_cause(error: BaseException) -> str:
    """The underlying cause of a store call's failure, said plainly (disk full, read-only,
    deleted or replaced); otherwise the error's first line."""
    e = sqlite_error(error) or error
    text = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    if getattr(e, "sqlite_errorname", "") == "SQLITE_READONLY_DBMOVED":
        return f"the database was deleted or moved while open ({text})"
    low = text.lower()
    for needle, said in STORE_CAUSES:
        if needle in low:
            return said.format(text)
    return text
