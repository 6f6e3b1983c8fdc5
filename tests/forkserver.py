"""The fork server of tests/forkrun.py: imports the heavy libraries once, then forks one real
process per request and runs `python -m MODULE ARGS` (or `python SCRIPT.py ARGS`) in it, as a
fresh interpreter would.

Requests are JSON lines on stdin; the answer to each is the child's pid, one line on stdout.
When a child ends, its exit status (as subprocess reports it: -N for signal N) is written to
the request's `status` file. tdrg itself is never imported here: a test may edit its code.
"""

from __future__ import annotations

import atexit
import json
import os
import runpy
import select
import signal
import sys
import threading
import traceback

PRELOAD = (
    "torch",
    "torch._dynamo",
    "torch.optim",
    "numpy",
    "pandas",
    "mlflow",
    "mlflow.tracking",
    "mlflow.pytorch",
    "hydra",
    "hydra.core.global_hydra",
    "omegaconf",
    "gymnasium",
    "psutil",
    "sqlalchemy",
    "mlflow.store.tracking.sqlalchemy_store",
)


def _warm() -> None:
    """What every run's first model save pays once per process (torch.export's set-up, MLflow's
    check of the requirements against the installed packages, about 1 s here), paid here once
    instead of in each child: the same `mlflow.pytorch.save_model` call tdrg makes, on a
    throwaway net in a folder removed at once. Tiny tensors only: no OpenMP thread pool exists
    before a fork."""
    import tempfile

    import mlflow.pytorch
    import torch
    from mlflow.models import infer_signature

    net = torch.nn.Sequential(torch.nn.Linear(2, 2), torch.nn.ReLU(), torch.nn.Linear(2, 2))
    x = torch.zeros(2, 2)
    with torch.no_grad():
        y = net(x)
    with tempfile.TemporaryDirectory(prefix="tdrg-fork-warm-") as d:
        mlflow.pytorch.save_model(
            net,
            f"{d}/model",
            signature=infer_signature(x.numpy(), y.numpy()),
            input_example=x.numpy(),
            pip_requirements=[f"torch=={torch.__version__.split('+')[0]}"],
        )


def _become(req: dict) -> None:
    """Take req's session, folder, environment, standard files, path and argv."""
    if req["session"]:
        os.setsid()
    os.chdir(req["cwd"])
    os.environ.clear()
    os.environ.update(req["env"])
    fds = [
        os.open(os.devnull, os.O_RDONLY),
        os.open(req["out"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600),
        os.open(req["err"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600),
    ]
    for target, fd in enumerate(fds):
        os.dup2(fd, target)
        os.close(fd)
    sys.stdin = sys.__stdin__ = open(0, closefd=False)  # noqa: SIM115
    sys.stdout = sys.__stdout__ = open(1, "w", encoding="utf-8", closefd=False)  # noqa: SIM115
    sys.stderr = sys.__stderr__ = open(  # noqa: SIM115
        2, "w", encoding="utf-8", errors="backslashreplace", buffering=1, closefd=False
    )
    if req["module"].endswith(".py"):  # a script: `python PATH ARGS`
        sys.path[0] = os.path.dirname(os.path.abspath(req["module"]))
        sys.argv = [req["module"], *req["args"]]
    else:
        sys.path[0] = os.getcwd()  # what `python -m` puts first
        sys.argv = ["-m", *req["args"]]
    if "numpy" in sys.modules:
        sys.modules["numpy"].random.seed()  # a fresh interpreter's own global state


def _exit_code(e: SystemExit) -> int:
    """The exit status CPython gives an uncaught SystemExit."""
    if e.code is None:
        return 0
    if isinstance(e.code, int):
        return e.code
    print(e.code, file=sys.stderr)
    return 1


def _run(module: str) -> int:
    """Run `module` (or a script's path) as __main__; its exit status, after what the
    interpreter does at exit."""
    try:
        if module.endswith(".py"):
            runpy.run_path(module, run_name="__main__")
        else:
            runpy.run_module(module, run_name="__main__", alter_sys=True)
        code = 0
    except SystemExit as e:
        code = _exit_code(e)
    except KeyboardInterrupt:
        traceback.print_exc()
        code = -signal.SIGINT
    except BaseException:
        sys.excepthook(*sys.exc_info())
        code = 1
    threading._shutdown()  # as the interpreter does at exit: non-daemon threads first
    atexit._run_exitfuncs()
    for s in (sys.stdout, sys.stderr):
        s.flush()
    return code


def _child(req: dict) -> None:
    """Become `python -m MODULE ARGS` in req's folder, environment and files; never returns."""
    code = 1
    try:
        _become(req)
        code = _run(req["module"])
    except BaseException:
        traceback.print_exc()
    finally:
        if code == -signal.SIGINT:  # what CPython does on an uncaught KeyboardInterrupt
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGINT)
        os._exit(code & 0xFF)


def _reap(status: dict[int, str]) -> None:
    while status:
        try:
            pid, st = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        path = status.pop(pid, None)
        if path is not None:
            with open(path + ".tmp", "w") as f:
                f.write(str(os.waitstatus_to_exitcode(st)))
            os.replace(path + ".tmp", path)


def main() -> None:
    for name in PRELOAD:
        __import__(name)
    _warm()
    print("ready", flush=True)
    status: dict[int, str] = {}
    buf = b""
    while True:
        ready, _, _ = select.select([0], [], [], 0.02)
        _reap(status)
        if not ready:
            continue
        chunk = os.read(0, 65536)
        if not chunk:
            break
        buf += chunk
        while b"\n" in buf:
            line, buf = buf.split(b"\n", 1)
            req = json.loads(line)
            pid = os.fork()
            if pid == 0:
                _child(req)
            status[pid] = req["status"]
            os.write(1, f"{pid}\n".encode())
    while status:  # the client is gone: reap what is left, then go
        _reap(status)
        select.select([], [], [], 0.05)


if __name__ == "__main__":
    main()
