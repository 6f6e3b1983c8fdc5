"""A run's fixed cost: the wall seconds a run pays besides its training steps.

    python benchmarks/fixed_cost.py [--steps 10] [--small 2] [--large 8] [--repeats 1]

Times through the real CLI, into a fresh SQLite store each time:

- `single`: one `python -m tdrg.train train.steps=10` (a fresh process: Python, the imports,
  the store's creation, the run, its evaluation, figures and model);
- `sweep`: Grid World sweeps of `--small` and `--large` 10-step runs on one worker
  (`hydra.launcher.n_jobs=1`); the cost of one more run in a sweep is the difference of the
  two walls over the difference of their run counts (the imports and the store's opening are
  paid once per worker, not per run).

Training 10 steps takes about 0.1 s, so both numbers are what a run costs beyond its steps.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time


def wall(args: list[str]) -> float:
    """Seconds of one `python -m tdrg.train ARGS` in a fresh folder (its own store)."""
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-m", "tdrg.train", *args], cwd=d, capture_output=True, text=True
        )
        seconds = time.perf_counter() - t
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return seconds


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--small", type=int, default=2, help="runs in the smaller sweep")
    p.add_argument("--large", type=int, default=8, help="runs in the larger sweep")
    p.add_argument("--repeats", type=int, default=1, help="best of this many of each")
    a = p.parse_args()
    if not 0 < a.small < a.large:
        p.error("need 0 < --small < --large")
    common = [f"train.steps={a.steps}", "train.progress=false"]

    def sweep(n: int) -> float:
        return wall(["-m", f"seed=range({n})", "hydra.launcher.n_jobs=1", *common])

    single = min(wall(common) for _ in range(a.repeats))
    small = min(sweep(a.small) for _ in range(a.repeats))
    large = min(sweep(a.large) for _ in range(a.repeats))
    per_run = (large - small) / (a.large - a.small)
    print(f"fixed cost of a {a.steps}-step Grid World run (best of {a.repeats}), wall seconds")
    print(f"{'measure':<40} {'seconds':>8}")
    print(f"{'single run, fresh process':<40} {single:8.2f}")
    print(f"{f'sweep of {a.small} runs, one worker':<40} {small:8.2f}")
    print(f"{f'sweep of {a.large} runs, one worker':<40} {large:8.2f}")
    print(f"{'one more run in a sweep':<40} {per_run:8.2f}")
    print(f"{'worker start (imports, store)':<40} {small - a.small * per_run:8.2f}")


if __name__ == "__main__":
    main()
