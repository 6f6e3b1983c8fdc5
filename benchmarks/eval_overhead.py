"""Share of a quick run's wall time spent in evaluation and in tracking, per env.

    python benchmarks/eval_overhead.py [--envs gridworld cartpole ...] [--steps N]

Runs one real quick-scale TD run per env into a temporary MLflow store and prints a table
(wall time of the whole run, training, evaluation, tracking, and their shares).
"""

from __future__ import annotations

import argparse
import tempfile
import time

from hydra import compose, initialize_config_dir

from tdrg.config import register, to_config
from tdrg.run.job import run
from tdrg.run.registry import env_names
from tdrg.train import CONF_DIR


def measure(env: str, store: str, steps: int | None) -> dict[str, float]:
    overrides = [
        f"env={env}",
        f"tracking.uri=sqlite:///{store}/mlflow.db",
        f"tracking.artifact_root={store}/artifacts",
        "train.progress=false",
    ]
    if steps:
        overrides.append(f"train.steps={steps}")
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = to_config(compose(config_name="config", overrides=overrides))
    t0 = time.perf_counter()
    (out,) = run(cfg, progress=False)
    wall = time.perf_counter() - t0
    return {"steps": cfg.train.steps, "wall": wall, **out}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--envs", nargs="+", default=list(env_names()))
    p.add_argument("--steps", type=int, default=None, help="override train.steps")
    args = p.parse_args()
    register()
    rows = []
    with tempfile.TemporaryDirectory() as store:
        for env in args.envs:
            rows.append((env, measure(env, store, args.steps)))
    head = (
        f"{'env':<12}{'steps':>7}{'run s':>9}{'train s':>9}{'eval s':>9}{'track s':>9}"
        f"{'eval %':>8}{'track %':>8}{'both %':>8}"
    )
    print(head)
    print("-" * len(head))
    for env, r in rows:
        e, t = r["eval_seconds"] / r["wall"], r["tracking_seconds"] / r["wall"]
        print(
            f"{env:<12}{r['steps']:>7}{r['wall']:>9.1f}{r['train_seconds']:>9.1f}"
            f"{r['eval_seconds']:>9.2f}{r['tracking_seconds']:>9.2f}"
            f"{100 * e:>8.1f}{100 * t:>8.1f}{100 * (e + t):>8.1f}"
        )


if __name__ == "__main__":
    main()
