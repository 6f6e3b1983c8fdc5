"""Concurrent training processes into one tracking server: points kept against expected,
duplicates, runs left RUNNING, the server's request latency, and a database restart mid-load.

    python benchmarks/server_load.py [--n 4 16 32] [--backends sqlite postgres]
        [--restart no yes] [--steps 400] [--workers 4] [--root DIR]

For each backend, a fresh store and one real `mlflow server` over it (`--workers`, MLflow's
default 4): SQLite, a file; PostgreSQL, a cluster of the project's own (tdrg/tracking/postgres.py,
Debian's package, as `make postgres` starts it). First a reference run trains alone; then, for
each N and restart setting, N `python -m tdrg.train` processes (Grid World, [8, 8] nets, every
step logged, seeds never used before) start at once into an experiment of their own, while a
probe logs one point every 0.25 s into a run of its own and times each call: the latency columns
are those calls' (a write through the server into the database, as training's are).

`restart yes`: once half the cell's runs exist, the database restarts. PostgreSQL: `pg_ctl
restart -m fast` (open connections cut). SQLite has no database server: the tracking server is
killed (SIGKILL) and started again on the same file. A job that could not reach the server in
time spools its data and exits 3 (docs/server.md); those spools are replayed once the server
answers again; a job that lost the server before its run existed says so in one line (exit 2,
"run the same command once it answers") and is run again, as that line asks (`rerun`).

Then the store is read directly (SQL through SQLAlchemy, not through the server): for every run
and metric key (`system/` ones left out: their count follows wall time), the steps it holds
against the reference run's. `lost` counts steps the reference has that a run lacks (a missing
run loses all of its), `dup` points stored twice for one step.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import requests
import sqlalchemy as sa

from tdrg.tracking import postgres
from tdrg.tracking.serve import MlflowServer, free_port
from tdrg.tracking.store_setup import prepare_sqlite

COUNTS = sa.text(
    "SELECT r.name, r.status, m.key, COUNT(m.step), COUNT(DISTINCT m.step) FROM runs r "
    "JOIN experiments e ON r.experiment_id = e.experiment_id "
    "LEFT JOIN metrics m ON m.run_uuid = r.run_uuid "
    "WHERE e.name = :exp AND r.lifecycle_stage = 'active' "
    "GROUP BY r.run_uuid, r.name, r.status, m.key"
)

UNREACHABLE = re.compile(r"^tdrg: error: tracking server \S+ (is )?unreachable \(")
"""The two lines of a job that trained nothing since the server was gone: its store check's,
`... is unreachable (ConnectionError)`, and `... unreachable (no MLflow run was created); run
the same command once it answers`."""


@dataclass
class Cell:
    backend: str
    n: int
    restart: bool
    runs: int = 0
    finished: int = 0
    running: int = 0
    points: int = 0
    expected: int = 0
    lost: int = 0
    dup: int = 0
    spooled: int = 0
    rerun: int = 0
    failed_jobs: int = 0
    probe_ok: int = 0
    probe_failed: int = 0
    p50_ms: float = float("nan")
    p99_ms: float = float("nan")
    outage_s: float = 0.0
    wall_s: float = 0.0
    notes: list[str] = field(default_factory=list)


class Backend:
    """A store and the tracking server over it; `restart_database()` as the module says."""

    def __init__(self, name: str, root: Path, workers: int) -> None:
        self.name, self.root = name, root
        if name == "postgres":
            self.cluster = postgres.Cluster(root / "pgdata", free_port())
            self.cluster.start()
            self.store = self.cluster.uri
        else:
            db = root / "server.db"
            prepare_sqlite(db, f"sqlite:///{db}")
            self.store = f"sqlite:///{db}"
        self.server = MlflowServer(self.store, root / "server", workers=workers).start(600)
        self.engine = sa.create_engine(self.store, pool_pre_ping=True)  # lives through a restart

    @property
    def uri(self) -> str:
        return self.server.uri

    def restart_database(self) -> float:
        """Restart; the seconds the server could not write."""
        t = time.monotonic()
        if self.name == "postgres":
            self.cluster.restart()
        else:
            self.server.kill()
            self.server.start(600)
        return time.monotonic() - t

    def counts(self, experiment: str) -> list[tuple[str, str, str | None, int, int]]:
        with self.engine.connect() as c:
            return [tuple(r) for r in c.execute(COUNTS, {"exp": experiment})]

    def close(self) -> None:
        self.server.kill()
        self.engine.dispose()
        if self.name == "postgres":
            self.cluster.stop()


def train_cmd(uri: str, experiment: str, seed: int, steps: int, ck: Path) -> list[str]:
    return [
        sys.executable,
        "-m",
        "tdrg.train",
        "env=gridworld",
        f"seed={seed}",
        f"train.steps={steps}",
        "train.hidden=[8,8]",
        "train.log_every=1",
        f"eval.every={max(steps // 2, 1)}",
        "train.progress=false",
        f"tracking.uri={uri}",
        f"tracking.experiment={experiment}",
        f"checkpoint.dir={ck}",
    ]


def per_run(rows: list[tuple]) -> dict[str, tuple[str, dict[str, tuple[int, int]]]]:
    """Run name -> (status, {metric key: (points, distinct steps)})."""
    out: dict[str, tuple[str, dict[str, tuple[int, int]]]] = {}
    for name, status, key, points, steps in rows:
        keys = out.setdefault(name, (status, {}))[1]
        if key is not None and not key.startswith("system/"):
            keys[key] = (int(points), int(steps))
    return out


class Probe(threading.Thread):
    """One `log-batch` of one point every `every` s into its own run, each call timed."""

    def __init__(self, uri: str, run_id: str, every: float = 0.25) -> None:
        super().__init__(daemon=True)
        self.uri, self.run_id, self.every = uri, run_id, every
        self.ok: list[float] = []
        self.failed = 0
        self.stop = threading.Event()

    def run(self) -> None:
        s, step = requests.Session(), 0
        while not self.stop.is_set():
            body = {"run_id": self.run_id, "metrics": [{"key": "probe", "value": step}]}
            body["metrics"][0] |= {"timestamp": int(time.time() * 1000), "step": step}
            t = time.perf_counter()
            try:
                r = s.post(f"{self.uri}/api/2.0/mlflow/runs/log-batch", json=body, timeout=30)
                if r.ok:
                    self.ok.append(time.perf_counter() - t)
                else:
                    self.failed += 1
            except requests.RequestException:
                self.failed += 1
            step += 1
            self.stop.wait(self.every)


def probe_run(uri: str) -> str:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(uri)
    exp = client.get_experiment_by_name("load-probe")
    eid = exp.experiment_id if exp else client.create_experiment("load-probe")
    return client.create_run(eid, run_name="probe").info.run_id


def run_cell(be: Backend, cell: Cell, seed0: int, steps: int, ref: dict[str, tuple[int, int]]):
    exp = f"load-{cell.n}-{'restart' if cell.restart else 'steady'}"
    folder = be.root / exp
    folder.mkdir()
    probe = Probe(be.uri, probe_run(be.uri))
    probe.start()
    t0 = time.monotonic()
    cmds = [train_cmd(be.uri, exp, seed0 + i, steps, folder / "ck") for i in range(cell.n)]
    logs = [folder / f"job{i}.log" for i in range(cell.n)]
    procs = [
        subprocess.Popen(cmd, cwd=folder, stdout=log.open("w"), stderr=subprocess.STDOUT)
        for cmd, log in zip(cmds, logs, strict=True)
    ]
    if cell.restart:
        while len(per_run(be.counts(exp))) < max(cell.n // 2, 1):
            if all(p.poll() is not None for p in procs):
                cell.notes.append("every job ended before the restart")
                break
            time.sleep(0.5)
        else:
            cell.outage_s = be.restart_database()
    rcs = [p.wait(3600) for p in procs]
    for i, rc in enumerate(rcs):  # refused at its store check, or before its run existed
        if rc == 2 and UNREACHABLE.search(logs[i].read_text().strip().splitlines()[-1]):
            with logs[i].open("a") as log:
                rerun = subprocess.run(cmds[i], cwd=folder, stdout=log, stderr=subprocess.STDOUT)
            rcs[i], cell.rerun = rerun.returncode, cell.rerun + 1
    cell.wall_s = time.monotonic() - t0
    probe.stop.set()
    probe.join()
    cell.spooled = sum(rc == 3 for rc in rcs)
    cell.failed_jobs = sum(rc not in (0, 3) for rc in rcs)
    if cell.spooled:
        replay = [sys.executable, "-m", "tdrg.tracking", "replay", str(folder / "multirun")]
        out = subprocess.run(replay, cwd=folder, capture_output=True, text=True, timeout=1800)
        if out.returncode != 0:
            cell.notes.append(f"replay exit {out.returncode}: {out.stderr.strip()[-300:]}")
    judge(cell, per_run(be.counts(exp)), ref)
    cell.probe_ok, cell.probe_failed = len(probe.ok), probe.failed
    if probe.ok:
        ms = sorted(1000 * x for x in probe.ok)
        cell.p50_ms = statistics.median(ms)
        cell.p99_ms = ms[min(len(ms) - 1, int(0.99 * len(ms)))]


def judge(cell: Cell, runs: dict, ref: dict[str, tuple[int, int]]) -> None:
    """Fill the counts: every run against the reference's steps per key."""
    cell.runs = len(runs)
    cell.finished = sum(st == "FINISHED" for st, _ in runs.values())
    cell.running = sum(st == "RUNNING" for st, _ in runs.values())
    want = sum(steps for _, steps in ref.values())
    cell.expected = cell.n * want
    for _, keys in runs.values():
        cell.points += sum(steps for _, steps in keys.values())
        cell.dup += sum(points - steps for points, steps in keys.values())
        cell.lost += sum(max(0, s - keys.get(k, (0, 0))[1]) for k, (_, s) in ref.items())
    cell.lost += max(0, cell.n - cell.runs) * want


def reference(be: Backend, steps: int) -> dict[str, tuple[int, int]]:
    folder = be.root / "reference"
    folder.mkdir()
    cmd = train_cmd(be.uri, "load-reference", 99999, steps, folder / "ck")
    out = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=1800)
    if out.returncode != 0:
        raise SystemExit(f"the reference run failed: {out.stderr[-2000:]}")
    ((status, keys),) = per_run(be.counts("load-reference")).values()
    return keys


HEAD = (
    f"{'backend':<9} {'N':>3} {'restart':<7} {'runs':>4} {'FIN':>4} {'RUN':>4} {'points':>8} "
    f"{'expected':>8} {'lost':>5} {'dup':>5} {'spooled':>7} {'rerun':>5} {'p50 ms':>7} "
    f"{'p99 ms':>7} {'outage s':>8} {'wall s':>7}"
)


def row(c: Cell) -> str:
    return (
        f"{c.backend:<9} {c.n:>3} {'yes' if c.restart else 'no':<7} {c.runs:>4} "
        f"{c.finished:>4} {c.running:>4} {c.points:>8} {c.expected:>8} {c.lost:>5} {c.dup:>5} "
        f"{c.spooled:>7} {c.rerun:>5} {c.p50_ms:>7.1f} {c.p99_ms:>7.1f} {c.outage_s:>8.1f} "
        f"{c.wall_s:>7.1f}"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, nargs="+", default=[4, 16, 32])
    p.add_argument("--backends", nargs="+", default=["sqlite", "postgres"])
    p.add_argument("--restart", nargs="+", default=["no", "yes"], choices=["no", "yes"])
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--workers", type=int, default=4, help="the tracking server's --workers")
    p.add_argument("--root", type=Path, help="keep stores and logs here (default: tmp, removed)")
    p.add_argument("--json", type=Path, help="also write the cells as JSON here")
    a = p.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # stop servers and cluster too
    if "postgres" in a.backends and not postgres.installed():
        p.error(f"PostgreSQL is not installed: {postgres.INSTALL}")
    root = a.root or Path(tempfile.mkdtemp(prefix="tdrg-load-", dir="/tmp"))
    root.mkdir(parents=True, exist_ok=True)
    os.chmod(root, 0o755)  # as root, the cluster's owner (postgres) must reach its folder
    cells: list[Cell] = []
    print(f"{a.steps}-step Grid World runs, every step logged; server --workers {a.workers}")
    print(HEAD, flush=True)
    seed, refs = 20000, {}
    for name in a.backends:
        (root / name).mkdir(parents=True)
        os.chmod(root / name, 0o755)
        be = Backend(name, root / name, a.workers)
        try:
            ref = reference(be, a.steps)
            refs[name] = sum(steps for _, steps in ref.values())
            for n in a.n:
                for restart in a.restart:
                    cell = Cell(name, n, restart == "yes")
                    run_cell(be, cell, seed, a.steps, ref)
                    seed += n
                    cells.append(cell)
                    print(row(cell), flush=True)
                    for note in cell.notes:
                        print(f"  note: {note}", flush=True)
        finally:
            be.close()
    for name, points in refs.items():
        print(f"{name}: the reference run, trained alone, holds {points} points")
    if a.root is None:
        shutil.rmtree(root, ignore_errors=True)
    else:
        print(f"stores and job logs: {root}")
    if a.json:
        a.json.write_text(json.dumps([asdict(c) for c in cells], indent=1))


if __name__ == "__main__":
    main()
