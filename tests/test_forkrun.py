"""The suite's fast CLI start (tests/forkrun.py) behaves as a fresh `python -m` would: same
output, exit status, folder, environment and argv; a process of its own for signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests import forkrun

PROBE = """
import atexit, os, sys, threading, time
import numpy as np
here = os.getcwd()
print("cwd", here == os.environ["WANT_CWD"], "argv", sys.argv[1:], "path0", sys.path[0] == here)
print("np", np.random.randint(1 << 30), file=open("draw-" + str(os.getpid()), "w"))
threading.Thread(target=lambda: (time.sleep(0.2), print("thread done")), daemon=False).start()
atexit.register(lambda: print("at exit", flush=True))
print("to stderr", file=sys.stderr)
if sys.argv[1:] == ["sleep"]:
    time.sleep(60)
if sys.argv[1:] == ["raise"]:
    raise ValueError("boom")
sys.exit(int(sys.argv[1]) if sys.argv[1:] and sys.argv[1].isdigit() else 0)
"""


def _probe(tmp_path: Path) -> dict[str, str]:
    (tmp_path / "probe.py").write_text(PROBE)
    return {**os.environ, "WANT_CWD": str(tmp_path.resolve())}


def test_a_forked_command_says_and_exits_as_a_fresh_interpreter(tmp_path: Path) -> None:
    env = _probe(tmp_path)
    for args in (["3", "x"], ["raise"]):
        forked = forkrun.run("probe", args, tmp_path, env=env)
        fresh = subprocess.run(
            [sys.executable, "-m", "probe", *args],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert (forked.returncode, forked.stdout) == (fresh.returncode, fresh.stdout)
        assert forked.stderr.splitlines()[0] == fresh.stderr.splitlines()[0] == "to stderr"
        assert forked.stderr.splitlines()[-1] == fresh.stderr.splitlines()[-1]
    assert forked.returncode == 1 and "ValueError: boom" in forked.stderr
    ok = forkrun.run("probe", ["3", "x"], tmp_path, env=env)
    assert ok.stdout.splitlines() == [
        "cwd True argv ['3', 'x'] path0 True",
        "thread done",
        "at exit",
    ]
    assert ok.returncode == 3
    draws = {p.read_text() for p in tmp_path.glob("draw-*")}
    assert len(draws) == len(list(tmp_path.glob("draw-*"))) == 5  # numpy: a state each


def test_a_forked_command_is_a_process_of_its_own(tmp_path: Path) -> None:
    env = _probe(tmp_path)
    proc = forkrun.popen("probe", ["sleep"], tmp_path, env=env, start_new_session=True)
    time.sleep(0.5)
    assert proc.poll() is None and proc.pid != os.getpid()
    assert os.getpgid(proc.pid) == proc.pid  # start_new_session: a group of its own
    os.killpg(proc.pid, signal.SIGKILL)
    assert proc.wait(30) == -signal.SIGKILL
    out, _ = proc.communicate()
    assert "at exit" not in out  # SIGKILL: nothing ran at exit


def test_other_python_settings_get_a_fresh_interpreter(tmp_path: Path) -> None:
    env = {**_probe(tmp_path), "PYTHONHASHSEED": "123"}
    assert not forkrun.forking(env)
    assert isinstance(forkrun.popen("probe", ["0"], tmp_path, env=env), subprocess.Popen)
