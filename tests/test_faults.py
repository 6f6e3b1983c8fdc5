"""Every fault a user can meet, through the real CLI: one row per fault, one true line each.

A row is a `Fault`: its set-up (run in the test's empty working folder), the command's
arguments, the exit status and last stderr line it must give, and a check of what it left
(the store, the folders). Add a fault by adding a row.

Read-only stores: the tests run as root, whom permission bits do not stop, so they use
`chattr +i` (an immutable file or folder refuses writes even to root) and a plain file where
the store's folder should be. Rows that need `chattr` skip where it is not available.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tdrg.run import checkpoint
from tests import forkrun
from tests.test_train_cli import TINY, cli, runs_in

DB = Path("mlruns/mlflow.db")


@dataclass(frozen=True)
class Fault:
    name: str
    args: list[str]
    setup: Callable[[Path], None] | None = None
    rc: int = 2
    line: str | None = None
    """A regex the last line of stderr must match (`tdrg: error: ` is prepended)."""
    check: Callable[[Path], None] | None = None
    seconds: float = 120.0
    """Upper bound on the command's wall time (this 2-core machine is shared: generous)."""
    needs_chattr: bool = False
    slow: bool = False
    during: Callable[[Path, subprocess.Popen[str]], None] | None = None
    """Acts on the command while it runs (a signal, a removed folder, a killed server)."""
    tiny: bool = True
    """Prepend the tiny training size (rows that must train a while bring their own)."""
    prefix: str = "tdrg: error: "
    only_line: bool = True
    """stderr holds that one line only (False: Hydra's "Error executing job" may precede it)."""


# --- set-ups and checks ------------------------------------------------------------------


def chattr(*paths: Path, flag: str = "+i") -> None:
    subprocess.run(["chattr", flag, *map(str, paths)], check=True)


def has_chattr(tmp: Path) -> bool:
    if shutil.which("chattr") is None:
        return False
    probe = tmp / ".chattr-probe"
    probe.write_text("x")
    try:
        ok = subprocess.run(["chattr", "+i", str(probe)], capture_output=True).returncode == 0
        if ok:
            chattr(probe, flag="-i")
        return ok
    finally:
        probe.unlink()


def unfreeze(root: Path) -> None:
    if shutil.which("chattr"):
        subprocess.run(["chattr", "-R", "-i", str(root)], capture_output=True)


def make_store(cwd: Path) -> None:
    from tdrg.tracking import open_store

    open_store(f"sqlite:///{cwd / DB}")


def frozen_empty_store_folder(cwd: Path) -> None:
    (cwd / "mlruns").mkdir()
    chattr(cwd / "mlruns")


def frozen_store(cwd: Path) -> None:
    make_store(cwd)
    chattr(cwd / DB, cwd / "mlruns")


def frozen_db_only(cwd: Path) -> None:
    make_store(cwd)
    chattr(cwd / DB)


def file_named_mlruns(cwd: Path) -> None:
    (cwd / "mlruns").write_text("not a folder\n")


def no_job_started(cwd: Path) -> None:
    """No run, and no job folder in the sweep's (the preflight refused before any worker)."""
    no_runs(cwd)
    (sweep,) = [p for p in (cwd / "multirun").iterdir() if p.name != "single"]
    assert sorted(p.name for p in sweep.iterdir()) == ["multirun.yaml"]


def earlier_job_folder(folder: str) -> Callable[[Path], None]:
    def setup(cwd: Path) -> None:
        job = cwd / folder / "0"
        job.mkdir(parents=True)
        (job / "train.log").write_text("an earlier job's log\n")

    return setup


def earlier_log_kept(folder: str) -> Callable[[Path], None]:
    def check(cwd: Path) -> None:
        assert (cwd / folder / "0" / "train.log").read_text() == "an earlier job's log\n"
        assert sorted(p.name for p in (cwd / folder).iterdir()) == ["0"]

    return check


def tables(db: Path, mode: str = "ro") -> set[str]:
    con = sqlite3.connect(f"file:{db}?mode={mode}", uri=True)
    try:
        return {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    finally:
        con.close()


KILLER = r"""
import sqlite3, subprocess, sys, time
from pathlib import Path
cwd, code = Path(sys.argv[1]), sys.argv[2]
p = subprocess.Popen([sys.executable, "-c", code], cwd=cwd, stderr=subprocess.DEVNULL)
while p.poll() is None:
    for f in (cwd / "mlruns").glob("*.db") if (cwd / "mlruns").is_dir() else []:
        try:
            con = sqlite3.connect(f"file:{f}?mode=ro", uri=True, timeout=0.01)
            names = [r[0] for r in con.execute("SELECT name FROM sqlite_master")]
            con.close()
        except sqlite3.Error:
            continue
        if any(n.startswith("_alembic_tmp_") for n in names):
            p.kill()
            p.wait()
            print("killed", f.name)
            sys.exit(0)
    time.sleep(0.002)
print("not killed: schema creation finished first")
sys.exit(1)
"""
"""Start `code` in `cwd`, and SIGKILL it the moment a batch migration's temporary table
(`_alembic_tmp_*`) exists in any database under mlruns/: the middle of schema creation."""


def kill_during_schema_creation(code: str) -> Callable[[Path], None]:
    def setup(cwd: Path) -> None:
        out = subprocess.run(
            [sys.executable, "-c", KILLER, str(cwd), code],
            capture_output=True,
            text=True,
            timeout=300,
            env={**os.environ, "TDRG_CACHE_DIR": str(cwd / "no-cache")},  # migrate, not copy
        )
        assert out.returncode == 0, out.stdout + out.stderr

    return setup


OPEN_STORE = "from tdrg.tracking import open_store; open_store('sqlite:///mlruns/mlflow.db')"
PLAIN_MLFLOW = (  # what tdrg did before the atomic set-up: MLflow builds the schema in place
    "from mlflow.tracking import MlflowClient; "
    "MlflowClient('sqlite:///mlruns/mlflow.db').search_experiments()"
)


def no_runs(cwd: Path) -> None:
    if (cwd / DB).is_file():
        assert runs_in(cwd) == []


def store_untouched(cwd: Path) -> None:
    unfreeze(cwd)
    assert runs_in(cwd) == []


def mlruns_file_kept(cwd: Path) -> None:
    assert (cwd / "mlruns").read_text() == "not a folder\n"


def one_finished_run(cwd: Path) -> None:
    runs = runs_in(cwd)
    assert [r.info.status for r in runs] == ["FINISHED"]
    assert not any(t.startswith("_alembic_tmp_") for t in tables(cwd / DB))


def store_never_half_made(cwd: Path) -> None:
    """The next command works, and not by repairing: the kill left no half-made store."""
    one_finished_run(cwd)
    assert not list((cwd / "mlruns").glob("mlflow.db.half-made-*"))


def half_made_moved_aside(cwd: Path) -> None:
    one_finished_run(cwd)
    moved = (cwd / "mlruns").glob("mlflow.db.half-made-*")
    (aside,) = [p for p in moved if not p.name.endswith(("-journal", "-wal", "-shm"))]
    assert any(t.startswith("_alembic_tmp_") for t in tables(aside, mode="rw"))


# --- faults while a job trains: kills, signals, a removed folder, a dead server -----------

SHORT = [  # trains for some seconds, with a checkpoint every 200 steps
    "train.steps=4000",
    "train.hidden=[16,16]",
    "train.log_every=10",
    "train.progress=false",
    "eval.every=500",
    "checkpoint.every=200",
    "checkpoint.dir=ck",
]
SWEPT = ["train.steps=12000" if a.startswith("train.steps=") else a for a in SHORT]
"""A 2-job sweep's args. SHORT trains in about 3 s, so one job could end (or be in its final
evaluation, past the last stop check) before the other's first checkpoint; these take about
three times as long, so both are mid-run when a fault strikes at `checkpoints(2)`."""


def start(cwd: Path, *args: str) -> subprocess.Popen[str]:
    """`python -m tdrg.train ARGS` started in `cwd`, in a process group of its own (what a
    terminal's Ctrl-C reaches); a process of its own (tests/forkrun.py)."""
    return forkrun.popen("tdrg.train", list(args), cwd, start_new_session=True)  # type: ignore[return-value]


def checkpoints(n: int) -> Callable[[Path, subprocess.Popen[str]], None]:
    """Wait until `n` checkpoints exist (the jobs are mid-run), then a little more."""

    def wait(cwd: Path, proc: subprocess.Popen[str]) -> None:
        end = time.monotonic() + 300
        while len(list((cwd / "ck").glob("*.pt"))) < n:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < end, "no checkpoint in time"
            time.sleep(0.2)
        time.sleep(1.0)

    return wait


def then(*steps: Callable[[Path, subprocess.Popen[str]], None]):
    def run(cwd: Path, proc: subprocess.Popen[str]) -> None:
        for step in steps:
            step(cwd, proc)

    return run


def send(sig: int) -> Callable[[Path, subprocess.Popen[str]], None]:
    def act(cwd: Path, proc: subprocess.Popen[str]) -> None:
        import psutil

        family = psutil.Process(proc.pid).children(recursive=True)
        (cwd / "family.txt").write_text("\n".join(str(p.pid) for p in family))
        proc.send_signal(sig)

    return act


def send_group(sig: int) -> Callable[[Path, subprocess.Popen[str]], None]:
    """`sig` to the command's whole process group, as a terminal's Ctrl-C sends it."""

    def act(cwd: Path, proc: subprocess.Popen[str]) -> None:
        send(0)(cwd, proc)  # records the family
        os.killpg(proc.pid, sig)

    return act


def send_group_twice(sig: int, gap: float) -> Callable[[Path, subprocess.Popen[str]], None]:
    """`sig` to the whole group, and again `gap` seconds later: a second Ctrl-C while the
    command stops (past signals.ECHO_SECONDS, so not the first one's echo)."""

    def act(cwd: Path, proc: subprocess.Popen[str]) -> None:
        send_group(sig)(cwd, proc)
        time.sleep(gap)
        with contextlib.suppress(ProcessLookupError):  # the whole group may be gone already
            os.killpg(proc.pid, sig)

    return act


def kill_td_worker(cwd: Path, proc: subprocess.Popen[str], sig: int = signal.SIGKILL) -> None:
    """SIGKILL the worker that trains the TD run, as the OOM killer would (or send `sig`)."""
    (td,) = [r for r in runs_in(cwd) if r.data.params.get("method.name") == "td"]
    os.kill(int(td.data.tags["tdrg.process.pid"]), sig)


def term_td_worker(cwd: Path, proc: subprocess.Popen[str]) -> None:
    kill_td_worker(cwd, proc, signal.SIGTERM)


def stopped_worker_resumed(cwd: Path) -> None:
    """The stopped worker's run KILLED by its own stop (checkpointed), the other FINISHED,
    the sweep's parent KILLED, never RUNNING; the same command again resumes the TD run."""
    runs = {r.data.params["method.name"]: r for r in runs_in(cwd)}
    assert runs["rg"].info.status == "FINISHED"
    assert runs["td"].info.status == "KILLED"
    assert runs["td"].data.tags["tdrg.status_reason"] == "Interrupted: stopped by SIGTERM"
    parents = [r for r in runs_in(cwd, parents=True) if r.info.run_name.startswith("sweep-")]
    assert [p.info.status for p in parents] == ["KILLED"]
    rerun_resumes_the_td_run(cwd)


def dead_worker_resumed(cwd: Path) -> None:
    """The healthy job FINISHED, the dead one's run KILLED with the reason; the same command
    again resumes it from its checkpoint."""
    runs = {r.data.params["method.name"]: r for r in runs_in(cwd)}
    assert runs["rg"].info.status == "FINISHED"
    assert runs["td"].info.status == "KILLED"
    reason = runs["td"].data.tags["tdrg.status_reason"]
    assert reason == "KILLED: worker died: signal 9 (SIGKILL), likely out of memory"
    rerun_resumes_the_td_run(cwd)


def rerun_resumes_the_td_run(cwd: Path) -> None:
    out = cli(cwd, "-m", "method=td,rg", *SWEPT)
    assert out.returncode == 0, out.stderr[-2000:]
    assert len(runs_in(cwd)) == 2
    runs = {r.data.params["method.name"]: r for r in runs_in(cwd)}
    assert [r.info.status for r in runs.values()] == ["FINISHED", "FINISHED"]
    assert int(runs["td"].data.tags["tdrg.resumed_from_step"]) > 0


TD_WORKER_DIED = (
    r"job #0's worker died: signal 9 \(SIGKILL\), likely out of memory; its runs td-s\S+ are "
    r"marked KILLED; 1 of 2 jobs finished, 1 worker died; run the same command again to resume$"
)


def td_worker_killed(
    name: str,
    extra: list[str],
    wait: Callable[[Path, subprocess.Popen[str]], None],
    check: Callable[[Path], None],
) -> Fault:
    """A row: a TD/RG sweep whose TD job's worker is SIGKILLed once `wait` returns."""
    return Fault(
        name,
        ["-m", "method=td,rg", *extra, *SWEPT],
        during=then(wait, kill_td_worker),
        rc=1,
        line=TD_WORKER_DIED,
        check=check,
        tiny=False,
        seconds=300,
        only_line=False,
        slow=True,
    )


def replacement_finished(cwd: Path) -> None:
    """The dead worker's job KILLED; the job after it FINISHED on a new worker."""
    runs = {r.data.params["method.name"]: r for r in runs_in(cwd)}
    assert runs["td"].info.status == "KILLED"
    assert runs["rg"].info.status == "FINISHED"
    assert runs["rg"].data.tags["tdrg.process.pid"] != runs["td"].data.tags["tdrg.process.pid"]


def remove_artifacts(cwd: Path, proc: subprocess.Popen[str]) -> None:
    shutil.rmtree(cwd / "mlruns" / "artifacts")


def killed_job(cwd: Path) -> None:
    """A job of SHORT killed with SIGKILL mid-run: its run is left RUNNING."""
    proc = start(cwd, *SHORT)
    checkpoints(1)(cwd, proc)
    proc.kill()
    proc.wait(30)
    assert [r.info.status for r in runs_in(cwd)] == ["RUNNING"]


def resumed_into_one_run(cwd: Path) -> None:
    (run,) = runs_in(cwd)
    assert run.info.status == "FINISHED" and int(run.data.tags["tdrg.resumed_from_step"]) > 0


def statuses(*expected: str) -> Callable[[Path], None]:
    def check(cwd: Path) -> None:
        assert sorted(r.info.status for r in runs_in(cwd)) == sorted(expected)

    return check


def stopped_whole(*expected: str) -> Callable[[Path], None]:
    """The runs end KILLED with the signal as reason, and no process of the command is left."""

    def check(cwd: Path) -> None:
        import psutil

        statuses(*expected)(cwd)
        assert all("stopped by SIG" in r.data.tags["tdrg.status_reason"] for r in runs_in(cwd))
        time.sleep(1.0)
        pids = [int(p) for p in (cwd / "family.txt").read_text().split()]
        left = [p for p in pids if psutil.pid_exists(p) and psutil.Process(p).status() != "zombie"]
        assert not left, left

    return check


SERVERS: dict[Path, Any] = {}


def server_up(cwd: Path) -> None:
    from tests.test_tracking_server import Server

    srv = SERVERS[cwd] = Server(cwd / "server").start()
    (cwd / "uri").write_text(srv.uri)


def server_killed_once_the_run_logs(cwd: Path, proc: subprocess.Popen[str]) -> None:
    from mlflow.tracking import MlflowClient

    srv = SERVERS[cwd]
    client, end = MlflowClient(srv.uri), time.monotonic() + 240
    while time.monotonic() < end and proc.poll() is None:
        exps = client.search_experiments()
        runs = client.search_runs([e.experiment_id for e in exps]) if exps else []
        if any(client.get_metric_history(r.info.run_id, "train/loss") for r in runs):
            break
        time.sleep(0.2)
    srv.kill()


def _server_runs(uri: str) -> list[Any]:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(uri)
    exps = client.search_experiments()
    return client.search_runs([e.experiment_id for e in exps]) if exps else []


def _wait_for(what: str, ok: Callable[[], bool], proc: subprocess.Popen[str]) -> None:
    end = time.monotonic() + 300
    while not ok():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, f"no {what} in time"
        time.sleep(0.2)


def _spool_dirs(cwd: Path) -> list[Path]:
    return [p.parent for p in cwd.glob("multirun/single/*/unsent/*/events.jsonl")]


def spooling_checkpointed(cwd: Path, proc: subprocess.Popen[str]) -> None:
    """Kill the server once the run logs, then wait until the run spools and a checkpoint
    is written after that (it holds points the store never got)."""
    server_killed_once_the_run_logs(cwd, proc)
    _wait_for("spool", lambda: bool(_spool_dirs(cwd)), proc)
    since = _spool_dirs(cwd)[0].stat().st_mtime
    _wait_for(
        "checkpoint after the spool",
        lambda: any(p.stat().st_mtime > since + 0.5 for p in (cwd / "ck").glob("*.pt")),
        proc,
    )


LONGER = [  # SHORT for ten times as many steps: the store is overwritten well before the end
    *[a if not a.startswith("train.steps=") else "train.steps=40000" for a in SHORT],
]
SPOOLED = [*SHORT, "tracking.uri={uri}", "tracking.retry_seconds=5"]


def spooled_then_killed(cwd: Path) -> None:
    """Server killed mid-run, the job SIGKILLed after a checkpoint into its spool, the server
    back: the rerun (the row's command) must take in the spool."""
    server_up(cwd)
    uri = (cwd / "uri").read_text()
    proc = start(cwd, *[a.format(uri=uri) for a in SPOOLED])
    spooling_checkpointed(cwd, proc)
    proc.kill()
    proc.wait(30)
    SERVERS[cwd].start()


def spool_removed_after_the_kill(cwd: Path) -> None:
    """As `spooled_then_killed`, then the spool's folder removed (`rm -rf` of the job folders)
    before the rerun: the points between the server's death and the checkpoint are gone."""
    spooled_then_killed(cwd)
    for where in _spool_dirs(cwd):
        shutil.rmtree(where)


def killed_and_resumable(cwd: Path) -> None:
    """The run stays KILLED (nothing trained into it), and resume=false trains it whole."""
    uri = SERVERS[cwd].uri
    (run,) = _server_runs(uri)
    assert run.info.status in ("KILLED", "RUNNING"), run.info.status  # its KILLED was spooled
    out = cli(cwd, *[a.format(uri=uri) for a in SPOOLED], "resume=false")
    assert out.returncode == 0, out.stderr[-2000:]
    fresh = [r for r in _server_runs(uri) if r.info.run_id != run.info.run_id]
    assert [r.info.status for r in fresh] == ["FINISHED"]


def _counts(uri: str, run_id: str) -> dict[str, int]:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(uri)
    keys = [k for k in client.get_run(run_id).data.metrics if not k.startswith("system/")]
    return {k: len(client.get_metric_history(run_id, k)) for k in sorted(keys)}


def every_point_once_after_replay(cwd: Path) -> None:
    """One FINISHED run with the points of an uninterrupted run, one each, before and after
    the old spool's replay (which keeps the run FINISHED)."""
    uri = SERVERS[cwd].uri
    (run,) = _server_runs(uri)
    ref = cli(cwd, *[a.format(uri=uri) for a in SPOOLED], "tracking.experiment=reference")
    assert ref.returncode == 0, ref.stderr[-2000:]
    (ref_run,) = [r for r in _server_runs(uri) if r.info.run_id != run.info.run_id]
    want = _counts(uri, ref_run.info.run_id)
    got = _counts(uri, run.info.run_id)
    if record := os.environ.get("TDRG_FAULT_COUNTS"):  # for a note: the measured counts
        with open(record, "a") as f:
            f.write(json.dumps({"resumed": got, "uninterrupted": want}) + "\n")
    assert run.info.status == "FINISHED", run.data.tags
    assert "tdrg.status_reason" not in run.data.tags  # the kill's reason is no longer true
    assert got == want
    for where in _spool_dirs(cwd):
        out = forkrun.run("tdrg.tracking", ["replay", str(where), "--force"], cwd, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        assert "0 metric points sent" in out.stdout, out.stdout
    after = [r for r in _server_runs(uri) if r.info.run_id == run.info.run_id]
    assert [r.info.status for r in after] == ["FINISHED"]
    assert _counts(uri, run.info.run_id) == want


def rerun_resumes_every_point(cwd: Path) -> None:
    """The server back, the same command again: the run resumes and ends with every point
    once, also after the spool's replay."""
    SERVERS[cwd].start()
    uri = SERVERS[cwd].uri
    (run,) = _server_runs(uri)
    assert run.info.status == "RUNNING"  # its KILLED went to the spool; the rerun reaps it
    out = cli(cwd, *[a.format(uri=uri) for a in SPOOLED])
    assert out.returncode == 0, out.stderr[-2000:]
    every_point_once_after_replay(cwd)


MOUNTS: list[Path] = []


def small_tmpfs(where: Path, size: str) -> None:
    """A new folder `where` on a tmpfs of `size` (unmounted after the row; skipped where
    mount is refused)."""
    where.mkdir()
    out = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {out.stderr.strip()}")
    MOUNTS.append(where)


def full_checkpoint_dir(cwd: Path) -> None:
    """ck/ on a 4 KiB tmpfs: no checkpoint of the run fits."""
    small_tmpfs(cwd / "ck", "4k")


def spool_on_a_full_disk(cwd: Path) -> None:
    """multirun/ (where the job's spool goes) on a 200 KiB tmpfs, a server up: once the server
    dies the spool fills the disk within the run."""
    small_tmpfs(cwd / "multirun", "200k")
    server_up(cwd)


def room_made_then_rerun_whole(cwd: Path) -> None:
    """It stopped at once (the checkpoint short of the end), the spool kept; room made (the
    tmpfs grown to 64 MiB in place), the server back, the same command: the run takes in what
    its spool holds, resumes, and ends with every point once, as an uninterrupted run."""
    (ck,) = (cwd / "ck").glob("*.pt")
    steps = int(checkpoint.load(ck)["loop"]["step"])
    assert steps < 4000, steps  # it did not train on to the end
    assert _spool_dirs(cwd), "the spool was not kept"
    grow = ["mount", "-o", "remount,size=64m", str(cwd / "multirun")]
    subprocess.run(grow, check=True, capture_output=True)
    rerun_resumes_every_point(cwd)


def finished_with_a_warning(cwd: Path) -> None:
    """The run trained to its end; each failed checkpoint was one warning with its cause."""
    statuses("FINISHED")(cwd)
    (log,) = cwd.glob("multirun/single/*/train.log")
    text = log.read_text()
    assert "not written: No space left on device" in text, text[-2000:]
    assert "training goes on, a stop now resumes from the start" in text
    assert "Traceback" not in text


def frozen_multirun(cwd: Path) -> None:
    (cwd / "multirun").mkdir()
    chattr(cwd / "multirun")


def truncated_checkpoint(cwd: Path) -> None:
    """A killed job whose checkpoint a crash of the disk cut in half."""
    killed_job(cwd)
    (ck,) = (cwd / "ck").glob("*.pt")
    ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 2])


def foreign_checkpoint(cwd: Path) -> None:
    """A killed job whose checkpoint file now holds another run's checkpoint (same shapes: a
    file copied over it, or another config's written under this name)."""
    import torch

    killed_job(cwd)
    (ck,) = (cwd / "ck").glob("*.pt")
    state = torch.load(ck, weights_only=True)
    state["keys"] = ["0" * 20]
    torch.save(state, ck)


def foreign_checkpoint_kept(cwd: Path) -> None:
    """The run is still KILLED (resumable) and the file is still there, for the user to judge."""
    statuses("KILLED")(cwd)
    assert len(list((cwd / "ck").glob("*.pt"))) == 1


def overwrite_store(cwd: Path, proc: subprocess.Popen[str]) -> None:
    """Garbage over the store's database, in place, while the run writes to it; again every
    half second until the run stops: garbage that lands inside a write transaction is healed
    when SQLite writes those pages back at its commit, and the run then ends unharmed."""
    end = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < end:
        with open(cwd / DB, "r+b") as f:
            f.write(b"not a database any more " * 400)
        time.sleep(0.5)


def freeze_run_artifacts(cwd: Path, proc: subprocess.Popen[str]) -> None:
    """The run's artifact folder stops taking files (immutable), its database is fine."""
    (cfg,) = (cwd / "mlruns" / "artifacts").rglob("config.yaml")
    chattr(cfg.parent)


def failed_with_every_point(cwd: Path) -> None:
    """FAILED, and yet every loss point and the final metrics reached the store."""
    from mlflow.tracking import MlflowClient

    (run,) = runs_in(cwd)
    assert run.info.status == "FAILED"
    assert "final/reward" in run.data.metrics
    client = MlflowClient(f"sqlite:///{cwd / DB}")
    loss = client.get_metric_history(run.info.run_id, "train/loss")
    assert len(loss) == 4000 // 10 + 1  # SHORT: a point every 10 steps, and step 0


def cache_under_a_file(cwd: Path) -> None:
    """TDRG_CACHE_DIR below a plain file: no folder can be made there, even by root."""
    (cwd / "file").write_text("x")
    os.environ["TDRG_CACHE_DIR"] = str(cwd / "file" / "cache")


def corrupt_cache(cwd: Path) -> None:
    """Build the default dataset into a private cache, then overwrite every entry."""
    cache = cwd / "cache"
    os.environ["TDRG_CACHE_DIR"] = str(cache)
    assert cli(cwd, "env=cartpole", *TINY).returncode == 0
    entries = [p for p in cache.rglob("*") if p.is_file()]
    assert entries
    for p in entries:
        p.write_bytes(b"garbage")
    shutil.rmtree(cwd / "mlruns")


# --- the table ---------------------------------------------------------------------------

FAULTS = [
    Fault(
        "unknown +key in a group",
        ["+train.stpes=500"],
        line=r"Could not add '\+train\.stpes': Key 'stpes' not in 'TrainConfig'$",
        check=no_runs,
    ),
    Fault(
        "unknown +key at the top",
        ["+nonsense=1"],
        line=r"Could not add '\+nonsense': Key 'nonsense' not in 'Config'$",
        check=no_runs,
    ),
    Fault(
        "unknown +key in a sweep",
        ["-m", "+eval.evry=5", "seed=0,1"],
        line=r"Could not add '\+eval\.evry': Key 'evry' not in 'EvalConfig'$",
        check=no_runs,
    ),
    Fault(
        "a sweep that lists one job twice",
        ["-m", "method=td,rg", "seed=0,1,0"],
        line=r"seed=0 is listed twice in the sweep: the same job would run twice$",
        check=no_runs,
    ),
    Fault(
        "Hydra flags that exclude each other",
        ["-m", "--cfg=hydra", "seed=0,1"],
        line=r"Only one of --run, --multirun, --cfg, --info and --shell_completion can be "
        r"specified \(see --hydra-help\)$",
        check=no_runs,
    ),
    Fault(
        "empty store folder is read-only",
        [],
        setup=frozen_empty_store_folder,
        line=r"tracking store sqlite:///mlruns/mlflow\.db: cannot write in folder mlruns "
        r"\(Operation not permitted\)",
        check=no_runs,
        seconds=90,  # MLflow alone retries an unopenable database for minutes
        needs_chattr=True,
    ),
    Fault(
        "read-only store folder in a sweep",
        ["-m", "seed=0,1"],
        setup=frozen_empty_store_folder,
        line=r"tracking store sqlite:///mlruns/mlflow\.db: cannot write in folder mlruns ",
        check=no_runs,
        seconds=90,
        needs_chattr=True,
    ),
    Fault(
        "populated store is read-only",
        [],
        setup=frozen_store,
        line=r"tracking store sqlite:///mlruns/mlflow\.db: cannot write in folder mlruns",
        check=store_untouched,
        seconds=90,
        needs_chattr=True,
    ),
    Fault(
        "store database is read-only",
        [],
        setup=frozen_db_only,
        line=r"tracking store sqlite:///mlruns/mlflow\.db: cannot write mlruns/mlflow\.db: "
        r"Operation not permitted$",
        check=store_untouched,
        seconds=90,
        needs_chattr=True,
    ),
    Fault(
        "a file named mlruns",
        [],
        setup=file_named_mlruns,
        line=r"tracking store sqlite:///mlruns/mlflow\.db: mlruns is a file, not a folder$",
        check=mlruns_file_kept,
        seconds=90,
    ),
    Fault(
        "unsupported tracking scheme",
        ["tracking.uri=garbage://x"],
        line=r"tracking\.uri 'garbage://x': scheme 'garbage' is not supported; "
        r"use one of: .*\bhttp://.*\bsqlite://",
        check=no_runs,
        seconds=90,
    ),
    Fault(
        "re-used sweep folder",
        ["-m", "hydra.sweep.dir=multirun/mine", "seed=0,1"],
        setup=earlier_job_folder("multirun/mine"),
        line=r"hydra\.sweep\.dir=multirun/mine already exists \(holds 0\); ",
        check=earlier_log_kept("multirun/mine"),
    ),
    Fault(
        "re-used run folder",
        ["hydra.run.dir=multirun/single/mine"],
        setup=earlier_job_folder("multirun/single/mine"),
        line=r"hydra\.run\.dir=multirun/single/mine already exists \(holds 0\); ",
        check=earlier_log_kept("multirun/single/mine"),
    ),
    Fault("unknown env", ["env=nope"], line=r".*Could not find 'env/nope'", check=no_runs),
    Fault("gamma at 1", ["gamma=1.0"], line=r"gamma must be in \[0, 1\), got 1\.0$", check=no_runs),
    Fault(
        "a bad value among a sweep's: refused before any job starts",
        ["-m", "gamma=0.9,1.0", "seed=range(20)"],
        line=r"gamma must be in \[0, 1\), got 1\.0$",
        check=no_job_started,
        seconds=90,
    ),
    Fault(
        "a seed past what the generators take",
        ["seed=100000000000000000000"],
        line=r"seed must be at most 4294967295 \(with trials=1: 4294967295\), got 1{1}0{20}$",
        check=no_runs,
    ),
    Fault(
        "negative steps",
        ["train.steps=-3"],
        line=r"train\.steps must be positive, got -3$",
        check=no_runs,
    ),
    Fault(
        "phi outside [0, 1] in a sweep",
        ["-m", "method=residual", "method.phi=2"],
        line=r"method\.phi must be in \[0, 1\], got 2\.0$",
        check=no_runs,
    ),
    Fault(
        "unreachable tracking server",
        ["tracking.uri=http://127.0.0.1:9"],
        line=r"tracking server http://127\.0\.0\.1:9 is unreachable",
        check=no_runs,
    ),
    Fault(
        "a diverging run",
        ["train.lr=1e30"],
        rc=1,
        line=r"run diverged \(loss is .*\); its MLflow run is marked FAILED$",
        check=statuses("FAILED"),
    ),
    Fault(
        "corrupt dataset cache",
        ["env=cartpole"],
        setup=corrupt_cache,
        rc=0,
        check=statuses("FINISHED"),
        slow=True,
    ),
    Fault(
        "dataset cache folder that cannot be made (the cache is optional)",
        ["env=cartpole"],
        setup=cache_under_a_file,
        rc=0,
        check=statuses("FINISHED"),
    ),
    Fault(
        "SIGKILL of a job, then the same command",
        SHORT,
        setup=killed_job,
        rc=0,
        check=resumed_into_one_run,
        tiny=False,
        seconds=300,
        slow=True,
    ),
    Fault(
        "SIGTERM to a sweep's parent",
        ["-m", "method=td,rg", *SWEPT],
        during=then(checkpoints(2), send(signal.SIGTERM)),
        rc=128 + signal.SIGTERM,
        prefix="tdrg: stopped by SIGTERM",
        line=r": marked KILLED \(checkpointed\): rg-s\S+, td-s\S+; "
        r"run the same command again to resume them$",
        check=stopped_whole("KILLED", "KILLED"),
        tiny=False,
        seconds=300,
        slow=True,
    ),
    *(
        Fault(
            what,
            SHORT,
            during=then(checkpoints(1), send(sig)),
            rc=128 + sig,
            prefix=f"tdrg: stopped by {sig.name}",
            line=r": marked KILLED \(checkpointed\): td-s\S+; run the same command again",
            check=stopped_whole("KILLED"),
            tiny=False,
            seconds=300,
            slow=True,
        )
        for what, sig in (
            ("Ctrl-C (SIGINT) to a single run", signal.SIGINT),
            ("SIGHUP to a single run (its terminal closed)", signal.SIGHUP),
        )
    ),
    Fault(
        "artifact folder removed mid-run",
        SHORT,
        during=then(checkpoints(1), remove_artifacts),
        rc=2,
        line=r"run \w+ is marked FAILED: artifacts it logged are missing from the store "
        r"\(config\.yaml",
        check=statuses("FAILED"),
        tiny=False,
        seconds=300,
        slow=True,
    ),
    # "tracking server killed mid-run" alone (exit 3, the spool line, replay): test_tracking_server
    Fault(
        "server killed, job SIGKILLed, rerun, replay",
        SPOOLED,
        setup=spooled_then_killed,
        rc=0,
        check=every_point_once_after_replay,
        tiny=False,
        seconds=400,
        slow=True,
    ),
    Fault(
        "server killed, job SIGKILLed, spool removed, rerun: refused, not a run with a hole",
        SPOOLED,
        setup=spool_removed_after_the_kill,
        rc=1,
        line=r"td-s0 \(run \w+\): the store holds train/loss up to step \d+ and its checkpoint "
        r"is at step \d+, but the spool \S+ that held the steps between is gone; replay it if "
        r"it was moved \(python -m tdrg\.tracking replay FOLDER\), or train the run anew with "
        r"resume=false$",
        check=killed_and_resumable,
        tiny=False,
        seconds=300,
        only_line=False,
        slow=True,
    ),
    Fault(
        "server killed, spool on a full disk: stops at once, one true line, rerun whole",
        SPOOLED,
        setup=spool_on_a_full_disk,
        during=server_killed_once_the_run_logs,
        rc=1,
        line=r"cannot write \S+/unsent/\w+/\S+: No space left on device \(.*\); run the same "
        r"command once there is room: it resumes$",
        check=room_made_then_rerun_whole,
        tiny=False,
        seconds=400,
        only_line=False,
        slow=True,
    ),
    Fault(
        "server killed, then SIGTERM: the line names the spool",
        SPOOLED,
        setup=server_up,
        during=then(spooling_checkpointed, send(signal.SIGTERM)),
        rc=128 + signal.SIGTERM,
        prefix="tdrg: stopped by SIGTERM: ",
        line=r".*; run data spooled to \S+/unsent/\w+; replay with: python -m tdrg\.tracking "
        r"replay \S+$",
        check=rerun_resumes_every_point,
        tiny=False,
        seconds=400,
        only_line=False,
        slow=True,
    ),
    Fault(
        "Ctrl-C (SIGINT) to a sweep's whole process group, and again 2.5 s later",
        ["-m", "method=td,rg", *SWEPT],
        during=then(checkpoints(2), send_group_twice(signal.SIGINT, 2.5)),
        rc=128 + signal.SIGINT,
        prefix="tdrg: stopped by SIGINT",
        line=r": marked KILLED \(checkpointed\): rg-s\S+, td-s\S+; "
        r"run the same command again to resume them$",
        check=stopped_whole("KILLED", "KILLED"),
        tiny=False,
        seconds=300,
        slow=True,
    ),
    td_worker_killed(
        "the only worker SIGKILLed mid-job: a new one takes the next job",
        ["hydra.launcher.n_jobs=1"],
        checkpoints(1),
        replacement_finished,
    ),
    td_worker_killed(
        "one worker of a 2-job sweep SIGKILLed (as by the OOM killer)",
        [],
        checkpoints(2),
        dead_worker_resumed,
    ),
    Fault(
        "SIGTERM to one worker of a 2-job sweep: its run KILLED, said truly",
        ["-m", "method=td,rg", *SWEPT],
        during=then(checkpoints(2), term_td_worker),
        rc=1,
        line=r"job #0's worker was stopped by SIGTERM; its runs td-s\S+ are marked KILLED "
        r"\(checkpointed\); 1 of 2 jobs finished, 1 worker stopped; run the same command again "
        r"to resume$",
        check=stopped_worker_resumed,
        tiny=False,
        seconds=300,
        only_line=False,
        slow=True,
    ),
    Fault(
        "checkpoint folder on a full file system",
        SHORT,
        setup=full_checkpoint_dir,
        rc=0,
        check=finished_with_a_warning,
        tiny=False,
        seconds=300,
        slow=True,
    ),
    Fault(
        "trials far beyond what one job can hold",
        ["trials=100000"],
        line=r"trials=100000 is more than 1000 stacked seeds in one job; split the seeds over "
        r"jobs \(-m seed=range\(0,N,1000\) trials=1000\)$",
        check=no_runs,
        seconds=60,
    ),
    Fault(
        "trials whose networks cannot fit the memory",
        ["trials=900", "train.hidden=[4096,4096]"],
        line=r"trials=900 needs about \d+\.\d GiB for its networks \(900 × \d+ params × 8 "
        r"copies\), more than the \d+\.\d GiB free on cpu; use fewer trials per job$",
        check=no_runs,
        seconds=60,
    ),
    Fault(
        "infinite tracking retry",
        ["tracking.retry_seconds=inf"],
        line=r"tracking\.retry_seconds must be in \(0, 3600\.0\], got inf$",
        check=no_runs,
        seconds=60,
    ),
    Fault(
        "init.from_run names a missing file",
        ["init.from_run=/missing/file.pt"],
        line=r"init\.from_run: /missing/file\.pt: no such file$",
        check=no_runs,
    ),
    Fault(
        "multirun/ is not writable",
        [],
        setup=frozen_multirun,
        line=r"hydra\.run\.dir=multirun/single/\S+: cannot write there "
        r"\(Operation not permitted\)$",
        check=no_runs,
        needs_chattr=True,
    ),
    Fault(
        "a truncated checkpoint",
        SHORT,
        setup=truncated_checkpoint,
        rc=1,
        line=r"checkpoint \S+\.pt is unreadable \(.*\); delete it to start over$",
        check=statuses("KILLED"),
        tiny=False,
        seconds=300,
        slow=True,
    ),
    Fault(
        "a checkpoint of another run at this run's path",
        SHORT,
        setup=foreign_checkpoint,
        rc=1,
        line=r"checkpoint \S+\.pt belongs to another run \(key 0{20}, this run's \w{20}\): "
        r"delete it to train this run from its start, or rerun with resume=false$",
        check=foreign_checkpoint_kept,
        tiny=False,
        seconds=300,
        slow=True,
    ),
    Fault(
        "store overwritten mid-run",
        LONGER,
        during=then(checkpoints(1), overwrite_store),
        rc=1,
        line=r"tracking store failed: the database was overwritten \(file is not a database\) "
        r"\(its MLflow run \w+ could not be marked KILLED",
        tiny=False,
        seconds=300,
        only_line=False,
        slow=True,
    ),
    Fault(
        "run's artifact folder not writable mid-run",
        SHORT,
        during=then(checkpoints(1), freeze_run_artifacts),
        rc=1,
        line=r"cannot write \S+: Operation not permitted \(its MLflow run \w+ is marked FAILED, "
        r"without error\.txt \(.*\)\)$",
        check=failed_with_every_point,
        tiny=False,
        seconds=300,
        only_line=False,
        needs_chattr=True,
        slow=True,
    ),
    Fault(
        "killed during the store's schema creation",
        [],
        setup=kill_during_schema_creation(OPEN_STORE),
        rc=0,
        check=store_never_half_made,
        slow=True,
    ),
    Fault(
        "store half-made by a killed older set-up",
        [],
        setup=kill_during_schema_creation(PLAIN_MLFLOW),
        rc=0,
        check=half_made_moved_aside,
        slow=True,
    ),
    # --- rows from the ui branch
    Fault(  # checkpoint.* is no MLflow param (only config.yaml): a rerun may change it
        "SIGKILL of a job, then the same command with another checkpoint.every",
        [a if not a.startswith("checkpoint.every=") else "checkpoint.every=300" for a in SHORT],
        setup=killed_job,
        rc=0,
        check=resumed_into_one_run,
        tiny=False,
        seconds=300,
        slow=True,
    ),
    # --- rows from the beyond branch
    Fault(
        "slip at 1",
        ["env.slip=1.0"],
        line=r"env\.slip must be in \[0, 1\), got 1\.0$",
        check=no_runs,
    ),
    Fault(
        "negative slip",
        ["env.slip=-0.1"],
        line=r"env\.slip must be in \[0, 1\), got -0\.1$",
        check=no_runs,
    ),
    Fault(
        "linear model without features",
        ["model=linear"],
        line=r"model=linear needs an env with given linear features \(env\.encoding=features, "
        r"e\.g\. env=baird\); env=gridworld with encoding onehot has none$",
        check=no_runs,
    ),
    Fault(
        "negative target period",
        ["method.target_period=-1"],
        line=r"method\.target_period must be non-negative \(0: no target network\), got -1$",
        check=no_runs,
    ),
    Fault(
        "target network online",
        ["setting=online", "method.target_period=10"],
        line=r"method\.target_period > 0 is offline only \(setting=offline\)$",
        check=no_runs,
    ),
    Fault(
        "double sampling on a random-play dataset",
        ["env=cartpole", "method=rg_ds"],
        line=r"method=rg_ds needs a second, independent next state per sample; env=cartpole's "
        r"dataset cannot draw one \(env=gridworld can\)$",
        check=no_runs,
    ),
]


@pytest.mark.parametrize(
    "fault",
    [pytest.param(f, id=f.name, marks=[pytest.mark.slow] if f.slow else []) for f in FAULTS],
)
def test_fault(tmp_path: Path, fault: Fault) -> None:
    if fault.needs_chattr and not has_chattr(tmp_path):
        pytest.skip("needs chattr +i (root on a file system with immutable files)")
    cache = os.environ.get("TDRG_CACHE_DIR")
    try:
        if fault.setup:
            fault.setup(tmp_path)
        uri = tmp_path / "uri"
        args = [a.format(uri=uri.read_text()) if uri.exists() else a for a in fault.args]
        flags = [a for a in args if a.startswith("-")]
        args = [*flags, *(TINY if fault.tiny else []), *[a for a in args if a not in flags]]
        t0 = time.monotonic()
        if fault.during is None:
            out = cli(tmp_path, *args)
            rc, err = out.returncode, out.stderr
        else:
            proc = start(tmp_path, *args)
            fault.during(tmp_path, proc)
            _, err = proc.communicate(timeout=fault.seconds)
            rc = proc.returncode
        seconds = time.monotonic() - t0
        assert rc == fault.rc, err[-3000:]
        assert seconds < fault.seconds, f"took {seconds:.0f} s"
        if fault.line is not None:
            lines = err.strip().splitlines()
            assert re.match(re.escape(fault.prefix) + fault.line, lines[-1]), lines[-1]
            assert "Traceback" not in err, err[-3000:]
            said = [ln for ln in lines if " INFO mlflow." not in ln]  # MLflow's set-up notes
            if fault.only_line:  # one line: no warning, no traceback
                assert said == lines[-1:], err[-3000:]
        if fault.check:
            fault.check(tmp_path)
    finally:
        unfreeze(tmp_path)
        if cache is not None:
            os.environ["TDRG_CACHE_DIR"] = cache  # a set-up may point it elsewhere
        if (srv := SERVERS.pop(tmp_path, None)) is not None:
            srv.kill()
        for m in [m for m in MOUNTS if m.is_relative_to(tmp_path)]:
            subprocess.run(["umount", str(m)], capture_output=True)
            MOUNTS.remove(m)


@pytest.mark.slow
def test_two_sweeps_started_together_get_their_own_folders(tmp_path: Path) -> None:
    """Same second, same default sweep dir pattern: no job folder is shared or overwritten,
    and every run's `tdrg.output_dir` holds that run's own config and log."""
    args = ["-m", "hydra/launcher=basic", "method=td,rg", *TINY]
    procs = [forkrun.popen("tdrg.train", [*args, f"seed={s}"], tmp_path) for s in (0, 1)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [e[-2000:] for _, e in outs]
    sweeps = sorted((tmp_path / "multirun").iterdir())
    assert len(sweeps) == 2
    runs = runs_in(tmp_path)
    assert len(runs) == 4
    dirs = {r.data.tags["tdrg.output_dir"]: r for r in runs}
    assert len(dirs) == 4
    for job_dir, r in dirs.items():
        overrides = (Path(job_dir) / ".hydra" / "overrides.yaml").read_text()
        assert f"seed={r.data.params['seed']}" in overrides
        assert f"method={r.data.params['method.name']}" in overrides
        assert f"{r.info.run_name}: final loss" in (Path(job_dir) / "train.log").read_text()


def test_stamps_differ_within_one_second() -> None:
    from tdrg.config import stamp

    stamps = {stamp() for _ in range(50)}
    assert len(stamps) == 50
    assert all(re.fullmatch(r"\d{4}-\d\d-\d\d_\d\d-\d\d-\d\d-[0-9a-f]{6}", s) for s in stamps)
