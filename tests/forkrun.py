"""The real CLI, started fast: `python -m tdrg.train ...` forked from a warm interpreter.

A fresh `python -m tdrg.train` spends about 13 s of a tiny run importing torch, MLflow and
Hydra (docs/performance.md), and the suite starts the CLI a few hundred times. So each pytest
worker keeps one fork server (tests/forkserver.py) that has imported those libraries, never
tdrg, and forks a child per command: a real process of its own (pid, process group, signals,
exit status, stdout and stderr, its own folder and environment) that runs the module as
`python -m` does. Only the interpreter's start-up is skipped.

`run` stands in for `subprocess.run([sys.executable, "-m", ...], capture_output=True,
text=True)`, `popen` for `subprocess.Popen(..., stdout=PIPE, stderr=PIPE, text=True)`; a
`module` that is a path ending in `.py` is run as a script (`python PATH ...`).
A command whose environment sets PYTHON* variables otherwise than the server's, and every
command where `TDRG_TEST_FORK=0`, gets a fresh interpreter instead.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SERVER = Path(__file__).with_name("forkserver.py")
_server: subprocess.Popen[str] | None = None
_env: dict[str, str] = {}
_tmp = ""
_count = 0


def _python_env(env: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in env.items() if k.startswith("PYTHON")}


def _start_server() -> subprocess.Popen[str]:
    global _server, _env, _tmp
    if _server is None or _server.poll() is not None:
        _env = dict(os.environ)
        _tmp = tempfile.mkdtemp(prefix="tdrg-fork-")
        _server = subprocess.Popen(
            [sys.executable, str(SERVER)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            cwd=_tmp,
        )
        assert _server.stdout is not None and _server.stdout.readline().strip() == "ready"
        atexit.register(_stop_server)
    return _server


def _stop_server() -> None:
    if _server is not None and _server.poll() is None:
        assert _server.stdin is not None
        _server.stdin.close()
        try:
            _server.wait(30)
        except subprocess.TimeoutExpired:
            _server.kill()
    shutil.rmtree(_tmp, ignore_errors=True)


def forking(env: dict[str, str]) -> bool:
    """Whether a command in `env` is forked (else a fresh interpreter runs it)."""
    if os.environ.get("TDRG_TEST_FORK", "1") == "0":
        return False
    now = _env if _server is not None and _server.poll() is None else dict(os.environ)
    return _python_env(env) == _python_env(now)


class Forked:
    """A forked command, with the part of subprocess.Popen's interface the tests use."""

    def __init__(self, module: str, args: list[str], cwd: Path, env: dict, session: bool):
        global _count
        server = _start_server()
        _count += 1
        base = Path(_tmp) / f"{os.getpid()}-{_count}"
        self._out, self._err, self._status = (f"{base}.{x}" for x in ("out", "err", "status"))
        req = {
            "module": module,
            "args": args,
            "cwd": str(Path(cwd).resolve()),
            "env": env,
            "session": session,
            "out": self._out,
            "err": self._err,
            "status": self._status,
        }
        assert server.stdin is not None and server.stdout is not None
        server.stdin.write(json.dumps(req) + "\n")
        server.stdin.flush()
        self.pid = int(server.stdout.readline())
        self.args = [sys.executable, *([module] if module.endswith(".py") else ["-m", module])]
        self.args += args
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None and os.path.exists(self._status):
            self.returncode = int(Path(self._status).read_text())
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if end is not None and time.monotonic() > end:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(0.01)
        assert self.returncode is not None
        return self.returncode

    def communicate(self, timeout: float | None = None) -> tuple[str, str]:
        self.wait(timeout)
        out, err = (Path(p).read_text(errors="replace") for p in (self._out, self._err))
        for p in (self._out, self._err, self._status):
            Path(p).unlink(missing_ok=True)
        return out, err

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


def popen(
    module: str,
    args: list[str],
    cwd: Path,
    env: dict[str, str] | None = None,
    start_new_session: bool = False,
) -> Forked | subprocess.Popen[str]:
    """The command started (forked where it can be), its output captured as text."""
    env = dict(os.environ if env is None else env)
    if forking(env):
        return Forked(module, args, cwd, env, start_new_session)
    return subprocess.Popen(
        [sys.executable, *([module] if module.endswith(".py") else ["-m", module]), *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=start_new_session,
    )


def run(
    module: str,
    args: list[str],
    cwd: Path,
    env: dict[str, str] | None = None,
    timeout: float = 600,
) -> subprocess.CompletedProcess[str]:
    """The command run to its end, as subprocess.run(..., capture_output=True, text=True)."""
    proc = popen(module, args, cwd, env)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise
    assert proc.returncode is not None
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
