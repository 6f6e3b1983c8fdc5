"""A PostgreSQL cluster of the project's own for a tracking server's store: Debian's binaries,
one folder, loopback only, trust authentication, one database `tdrg` owned by role `tdrg`.

`python -m tdrg.tracking postgres start|stop|restart|status --data DIR --port P` (and `make
postgres`) drive it; `Cluster.uri` is what `mlflow server --backend-store-uri` takes. PostgreSQL
refuses to run as root, so as root its programs run as Debian's `postgres` user."""

from __future__ import annotations

import argparse
import glob
import os
import pwd
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tdrg.tracking.names import TrackingError

OWNER = "postgres"
"""The system user Debian's package creates: the cluster's owner when we are root."""
INSTALL = "apt-get install postgresql (Debian's package)"


def bindir() -> Path:
    """The folder of initdb / pg_ctl / postgres: Debian's newest /usr/lib/postgresql/N/bin, or
    PATH; TrackingError in one line if PostgreSQL is not installed."""
    found = sorted(
        glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"), key=lambda p: int(Path(p).parts[4])
    )
    if found:
        return Path(found[-1]).parent
    if on_path := shutil.which("pg_ctl"):
        return Path(on_path).resolve().parent
    raise TrackingError(f"PostgreSQL is not installed (no pg_ctl): {INSTALL}")


def installed() -> bool:
    try:
        bindir()
    except TrackingError:
        return False
    return True


@dataclass(frozen=True)
class Cluster:
    """A cluster in `data` listening on host:port (TCP only; its socket file in `data`)."""

    data: Path
    port: int = 5433
    host: str = "127.0.0.1"
    database: str = "tdrg"
    user: str = "tdrg"

    @property
    def uri(self) -> str:
        return f"postgresql+psycopg2://{self.user}@{self.host}:{self.port}/{self.database}"

    @property
    def _opts(self) -> str:
        """The server's options: TCP on host:port only, its socket file in the folder."""
        return f"-h {self.host} -p {self.port} -k {self.data}"

    @property
    def log(self) -> Path:
        return self.data / "server.log"

    def _run(self, program: str, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        cmd = [str(bindir() / program), *args]
        if os.geteuid() == 0:
            cmd = ["runuser", "-u", OWNER, "--", *cmd]
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd="/")
        if check and out.returncode != 0:
            why = (out.stderr.strip() or out.stdout.strip()).splitlines()
            raise TrackingError(
                f"postgres {program} failed in {self.data}: {why[-1] if why else out.returncode}"
            )
        return out

    def _own(self) -> None:
        """Create the folder (0700, as PostgreSQL wants it) and, as root, give it to OWNER;
        one line if OWNER could not reach it."""
        self.data.mkdir(parents=True, exist_ok=True)
        os.chmod(self.data, 0o700)
        if os.geteuid() != 0:
            return
        try:
            owner = pwd.getpwnam(OWNER)
        except KeyError:
            raise TrackingError(f"no user {OWNER!r} to run PostgreSQL as: {INSTALL}") from None
        os.chown(self.data, owner.pw_uid, owner.pw_gid)
        reach = subprocess.run(["runuser", "-u", OWNER, "--", "test", "-w", str(self.data)])
        if reach.returncode != 0:
            raise TrackingError(
                f"PostgreSQL runs as user {OWNER!r} here (we are root) and it cannot reach "
                f"{self.data}: put the cluster under a folder it can reach, e.g. "
                "--data /var/lib/tdrg/postgres"
            )

    def init(self) -> bool:
        """Create the cluster if `data` holds none; True if it did."""
        if (self.data / "PG_VERSION").exists():
            return False
        if self.data.is_dir() and any(self.data.iterdir()):  # before taking it over
            raise TrackingError(f"{self.data} is not empty and holds no PostgreSQL cluster")
        self._own()
        self._run("initdb", "-D", str(self.data), "-U", self.user, "-A", "trust", "-E", "UTF8")
        return True

    def running(self) -> bool:
        return self._run("pg_ctl", "-D", str(self.data), "status", check=False).returncode == 0

    def start(self) -> None:
        """Create (if need be) and start the cluster, then its database; a no-op if running."""
        self.init()
        if not self.running():
            log = str(self.log)
            self._run("pg_ctl", "-D", str(self.data), "-l", log, "-o", self._opts, "-w", "start")
        self._wait()
        have = self._sql(f"SELECT 1 FROM pg_database WHERE datname = '{self.database}'")
        if not have.strip():
            self._run("createdb", *self._conn(), "-O", self.user, self.database)

    def stop(self) -> None:
        if self.running():
            self._run("pg_ctl", "-D", str(self.data), "-m", "fast", "-w", "stop")

    def restart(self) -> None:
        """Stop (fast: open connections are cut) and start again: what a database restart in
        the middle of a load looks like to the tracking server."""
        restart = ["-D", str(self.data), "-l", str(self.log), "-o", self._opts, "-m", "fast", "-w"]
        self._run("pg_ctl", *restart, "restart")  # -l: the new server's output is no pipe of ours
        self._wait()

    def _conn(self) -> list[str]:
        return ["-h", self.host, "-p", str(self.port), "-U", self.user]

    def _sql(self, query: str) -> str:
        psql = ["psql", *self._conn(), "-d", "postgres", "-tAc", query]
        return self._run(*psql).stdout

    def _wait(self, timeout: float = 60.0) -> None:
        end = time.monotonic() + timeout
        while self._run("pg_isready", *self._conn(), check=False).returncode != 0:
            if time.monotonic() > end:
                raise TrackingError(f"PostgreSQL in {self.data} did not accept connections")
            time.sleep(0.2)


def main(argv: list[str] | None = None) -> int:
    """`python -m tdrg.tracking postgres start|stop|restart|status|uri --data DIR --port P`."""
    p = argparse.ArgumentParser(prog="python -m tdrg.tracking postgres", description=__doc__)
    p.add_argument("action", choices=["start", "stop", "restart", "status", "uri"])
    p.add_argument("--data", type=Path, required=True, help="the cluster's folder")
    p.add_argument("--port", type=int, default=5433)
    args = p.parse_args(argv)
    cluster = Cluster(args.data.resolve(), args.port)
    try:
        if args.action == "uri":
            print(cluster.uri)
        elif args.action == "status":
            print(f"{'running' if cluster.running() else 'stopped'}: {cluster.uri}")
        else:
            getattr(cluster, args.action)()
            print(f"postgres {args.action}: {cluster.uri} (log {cluster.log})")
    except TrackingError as e:
        print(f"tdrg: error: {e}", file=sys.stderr)
        return 2
    return 0
