"""SIGTERM, SIGINT and SIGHUP (the terminal closed): stop every process of a command cleanly,
runs KILLED, checkpoints kept.

A signal is forwarded to this process's children (a sweep's workers) first. Inside the
training loop it only sets a flag: the loop writes a checkpoint at the next step boundary and
then raises `Interrupted`; anywhere else `Interrupted` is raised at once. A second signal
always raises at once. A process waiting on children (a sweep's parent) gives them
`GRACE_SECONDS` to exit, then kills what is left.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Iterator
from types import FrameType

from tdrg import handover

GRACE_SECONDS = 20.0
"""How long a sweep's parent waits for its workers to write checkpoints and close runs."""
HANDLED = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)

ECHO_SECONDS = 2.0
"""The same signal again this soon is the first one's echo (group and parent), not a second."""

_requested: int | None = None
_first_at = 0.0
_deferring = 0


class Interrupted(KeyboardInterrupt):
    """The command was told to stop by a signal (a KeyboardInterrupt: runs end KILLED)."""

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(f"stopped by {signal.Signals(self.signum).name}")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


_parent: int | None = None
"""A worker's parent pid at install: when it changes, the parent died (SIGKILL, OOM)."""


def requested() -> int | None:
    """The signal received while the loop deferred it, if any; in a worker whose sweep parent
    has died, SIGTERM: an orphan stops at its next step, checkpointed, its runs KILLED."""
    global _requested
    if _requested is None and _parent is not None and os.getppid() != _parent:
        _requested = signal.SIGTERM
    return _requested


def check() -> None:
    """Raise `Interrupted` if a deferred signal is pending (call at a safe point)."""
    if requested() is not None:
        raise Interrupted(_requested)  # type: ignore[arg-type]


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Within this block a first signal only sets the flag that `check` raises on."""
    global _deferring
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1


def _children() -> list:
    """This process's descendants that run jobs (not the resource trackers of joblib and
    multiprocessing: they exit by themselves once their parent has gone)."""
    import psutil

    try:
        kids = psutil.Process().children(recursive=True)
    except psutil.Error:
        return []
    out = []
    for p in kids:
        try:
            if "resource_tracker" not in " ".join(p.cmdline()):
                out.append(p)
        except psutil.Error:
            pass
    return out


def _forward(signum: int) -> list:
    kids = _children()
    for p in kids:
        with contextlib.suppress(Exception):
            p.send_signal(signum)
    return kids


def _wait(kids: list, grace: float) -> None:
    """Give forwarded children `grace` seconds to exit, then kill the rest."""
    import psutil

    if not kids:
        return
    _, alive = psutil.wait_procs(kids, timeout=grace)
    for p in alive:
        with contextlib.suppress(Exception):
            p.kill()


def _handler(signum: int, frame: FrameType | None) -> None:
    global _requested, _first_at
    first = _requested is None
    if not first and signum == _requested and time.monotonic() - _first_at < ECHO_SECONDS:
        return  # Ctrl-C reaches the whole process group, and the parent forwards it too
    if first:
        _first_at = time.monotonic()
    _requested = signum
    kids = _forward(signum)
    if first and _deferring:
        return  # the training loop checkpoints at its next step boundary, then raises
    _wait(kids, GRACE_SECONDS if first else 2.0)
    raise Interrupted(signum)


def install() -> None:
    """Handle SIGTERM, SIGINT and SIGHUP in this process (main thread only; else a no-op)."""
    global _requested, _parent
    _requested = None
    if handover.get("cli_pid") is None:  # the command's first process; workers inherit it
        handover.put(cli_pid=os.getpid())
    _parent = os.getppid() if in_worker() else None
    for s in HANDLED:
        with contextlib.suppress(ValueError):  # not the main thread
            signal.signal(s, _handler)


def stop_listening() -> None:
    """Ignore further signals while the command says how it stopped and exits: a signal after
    the first (a second Ctrl-C) has already cut the wait short; one more now would only turn
    the exit code and the last line into a traceback or a death by signal."""
    for s in HANDLED:
        with contextlib.suppress(ValueError):  # not the main thread
            signal.signal(s, signal.SIG_IGN)


def in_worker() -> bool:
    """Whether this process is a worker started by the command (a launcher's child)."""
    return int(handover.get("cli_pid", os.getpid())) != os.getpid()


def exit_worker(e: Interrupted) -> None:
    """End a worker process after it closed its runs, so its parent is not left waiting."""
    time.sleep(0.05)
    os._exit(e.exit_code)
