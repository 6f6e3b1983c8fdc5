"""A tiny real store for the report's tests: the real CLI at toy sizes (a few minutes on 2 cores).

`python tests/report/tiny_store.py DIR` builds DIR/mlflow.db (+ artifacts) once.
"""

from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: the repository root, for `tests`
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from tests import forkrun  # noqa: E402

COMMON = [
    "train.steps=40",
    "train.hidden=[16,16]",
    "train.log_every=10",
    "eval.every=10",
    "eval.draws=1",
    "eval.alphas=[0,0.1]",
    "train.progress=false",
    "hydra/launcher=basic",
]
RUNS = {
    "td_vs_rg_gridworld": ["experiment.trials.quick=2"],
    "td_vs_rg_cartpole": ["experiment.trials.quick=2"],
    "rg_then_td": ["experiment.trials.quick=1", "then.steps=20"],
    "bsg_gridworld": ["experiment.trials.quick=1"],
    "cartpole_online": ["experiment.trials.quick=1", "setting.batch_size=8", "setting.warmup=20"],
}


def build(
    root: Path, experiments: dict[str, list[str]] = RUNS, sweep_dir: Path | None = None
) -> str:
    """Run each experiment into `root`'s SQLite store (Hydra's job folders under `sweep_dir`,
    default root/multirun); the tracking URI."""
    root.mkdir(parents=True, exist_ok=True)
    uri = f"sqlite:///{root / 'mlflow.db'}"
    for name, extra in experiments.items():
        cmd = [
            "-m",
            f"+experiment={name}",
            *COMMON,
            *extra,
            f"tracking.uri={uri}",
            f"tracking.artifact_root={root / 'artifacts'}",
            f"hydra.sweep.dir={(sweep_dir or root / 'multirun') / name}",
        ]
        done = forkrun.run("tdrg.train", cmd, root)
        if done.returncode:
            raise RuntimeError(f"tdrg.train {' '.join(cmd)} failed:\n{done.stderr[-3000:]}")
    return uri


if __name__ == "__main__":
    only = sys.argv[2:]
    print(
        build(Path(sys.argv[1]).resolve(), {k: v for k, v in RUNS.items() if not only or k in only})
    )
