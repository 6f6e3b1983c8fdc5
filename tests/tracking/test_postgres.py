"""The project's own PostgreSQL cluster (tdrg/tracking/postgres.py): Debian's binaries, a real
server on a free loopback port, started, restarted and stopped (skipped where not installed)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
import sqlalchemy as sa

from tdrg.tracking import TrackingError, postgres
from tdrg.tracking.serve import free_port

pytestmark = pytest.mark.skipif(
    not postgres.installed(), reason=f"PostgreSQL is not installed: {postgres.INSTALL}"
)


@pytest.fixture
def folder() -> Iterator[Path]:
    """A folder in /tmp (as root the cluster runs as `postgres`, who cannot enter pytest's
    owner-only tmp folders)."""
    root = Path(tempfile.mkdtemp(prefix="tdrg-pg-test-", dir="/tmp"))
    root.chmod(0o755)
    yield root
    subprocess.run(["pkill", "-f", f"postgres -D {root}"], capture_output=True)
    shutil.rmtree(root, ignore_errors=True)


def select_one(uri: str) -> int:
    engine = sa.create_engine(uri)
    try:
        with engine.connect() as c:
            return c.execute(sa.text("SELECT 1")).scalar_one()
    finally:
        engine.dispose()


def test_a_cluster_starts_serves_its_database_restarts_and_stops(folder: Path) -> None:
    cluster = postgres.Cluster(folder / "data", free_port())
    assert cluster.uri == f"postgresql+psycopg2://tdrg@127.0.0.1:{cluster.port}/tdrg"
    cluster.start()
    try:
        assert cluster.running() and select_one(cluster.uri) == 1
        cluster.start()  # a second start: a no-op
        cluster.restart()
        assert cluster.running() and select_one(cluster.uri) == 1
    finally:
        cluster.stop()
    assert not cluster.running()
    cluster.start()  # the same folder again: its data kept, not created anew
    try:
        assert not cluster.init() and select_one(cluster.uri) == 1
    finally:
        cluster.stop()


def test_a_folder_holding_other_files_is_refused_in_one_line(folder: Path) -> None:
    (folder / "data").mkdir()
    (folder / "data" / "notes.txt").write_text("mine")
    with pytest.raises(TrackingError, match=r"is not empty and holds no PostgreSQL cluster"):
        postgres.Cluster(folder / "data", free_port()).start()
    assert (folder / "data" / "notes.txt").read_text() == "mine"
    assert (folder / "data").stat().st_uid == (folder / "data" / "notes.txt").stat().st_uid


def test_the_cli_starts_and_stops_it(folder: Path) -> None:
    data, port = folder / "data", str(free_port())
    cmd = [sys.executable, "-m", "tdrg.tracking", "postgres"]
    up = subprocess.run([*cmd, "start", "--data", str(data), "--port", port], capture_output=True)
    assert up.returncode == 0, up.stderr
    assert f"postgres start: postgresql+psycopg2://tdrg@127.0.0.1:{port}/tdrg" in up.stdout.decode()
    status = subprocess.run(
        [*cmd, "status", "--data", str(data), "--port", port], text=True, capture_output=True
    )
    assert status.stdout.startswith("running: ")
    down = subprocess.run([*cmd, "stop", "--data", str(data), "--port", port], capture_output=True)
    assert down.returncode == 0, down.stderr
    status = subprocess.run(
        [*cmd, "status", "--data", str(data), "--port", port], text=True, capture_output=True
    )
    assert status.stdout.startswith("stopped: ")
