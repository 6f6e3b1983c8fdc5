"""CUDA path check and paper-size step timings, for a GPU machine (a few minutes at most).

    python benchmarks/gpu_check.py [--steps 200] [--time-steps 20]

1. trains TD and RG on Grid World and Cart Pole (paper width, float32, TF32 off) for --steps
   steps on the CPU and on CUDA from the same initial parameters and compares the losses;
2. times paper-size full-batch steps per env on CUDA (TF32 off and on), one by one and as
   stacked trials (`trials=K`), and prints a table;
3. times `make paper-gridworld device=cuda`'s stacked jobs (80 Grid World trials a method) and
   prints the study's training time.
Exits non-zero if CUDA is absent or results differ.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace

import torch
from hydra import compose, initialize_config_dir

from tdrg.config import register, to_config
from tdrg.data.transitions import distinct
from tdrg.run import registry
from tdrg.run.registry import make_env
from tdrg.train import CONF_DIR
from tdrg.training import api


def setup(env_name: str, overrides: tuple[str, ...] = ()):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = to_config(
            compose(
                config_name="config",
                overrides=[f"env={env_name}", "scale=paper", "train.progress=false", *overrides],
            )
        )
    env = make_env(cfg.env)
    return cfg, env, distinct(registry.dataset(env, cfg.data))


def learner_on(device: torch.device, cfg, env, data, method: str, k: int = 1):
    """The product's learner (tdrg.training.api) for k stacked members on `device`."""
    run = replace(cfg, method=replace(cfg.method, name=method), trials=k)
    nets = [net.to(device) for net in api.build_nets(run, env, list(range(k)))]
    return api.make_learner(run, env, nets, device, torch.float32, data=data)


def losses_on(device: torch.device, cfg, env, data, method: str) -> list[float]:
    history = api.train(learner_on(device, cfg, env, data, method), cfg.train)
    return [values["loss"] for _, values in history.logs[0]]


def timed(device: torch.device, cfg, env, data, method: str, n: int, k: int = 1) -> float:
    """Seconds per trial-step (k stacked members share one step, lr schedule included)."""
    learner = learner_on(device, cfg, env, data, method, k)

    def step() -> None:
        learner.update(learner.losses(0).sum())

    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    for _ in range(3):
        step()
    sync()
    t = time.perf_counter()
    for _ in range(n):
        step()
    sync()
    return (time.perf_counter() - t) / n / k


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=200, help="steps of the CPU/CUDA comparison")
    p.add_argument("--time-steps", type=int, default=20)
    p.add_argument(
        "--smoke", action="store_true", help="no GPU: run every path on the CPU at tiny sizes"
    )
    args = p.parse_args()
    if not torch.cuda.is_available() and not args.smoke:
        print("gpu_check: no CUDA device visible to torch", file=sys.stderr)
        return 2
    register()
    cpu = torch.device("cpu")
    cuda = torch.device("cuda") if torch.cuda.is_available() else cpu
    small = ("train.hidden=[16,16]",) if args.smoke else ()
    torch.backends.cuda.matmul.allow_tf32 = False
    torch.set_flush_denormal(True)
    name = torch.cuda.get_device_name(0) if cuda.type == "cuda" else ""
    name = "CPU (smoke run)" if cuda.type == "cpu" else name
    print(f"device: {name}, torch {torch.__version__}, CUDA {torch.version.cuda}")
    ok = True
    print(f"\n1. CPU vs CUDA, float32, TF32 off, {args.steps} steps (loss every 10 steps)")
    for env_name in ("gridworld", "cartpole"):
        cfg, env, data = setup(
            env_name, (f"train.steps={args.steps}", "train.log_every=10", *small)
        )
        for method in ("td", "rg"):
            a, b = losses_on(cpu, cfg, env, data, method), losses_on(cuda, cfg, env, data, method)
            rel = max(abs(x - y) / max(abs(x), 1e-30) for x, y in zip(a, b, strict=True))
            first = abs(a[0] - b[0]) / abs(a[0])
            good = first < 1e-5 and rel < 1e-2
            ok &= good
            print(
                f"  {env_name:<10}{method:<4} initial loss rel diff {first:.1e}, max rel diff over "
                f"training {rel:.1e}, final CPU {a[-1]:.3e} CUDA {b[-1]:.3e}  "
                + ("ok" if good else "DIFFERENT")
            )
    print(f"\n2. paper-size steps on CUDA ({args.time_steps} timed steps each), trial-steps/s")
    print(f"  {'env':<12}{'meth':<5}{'U':>7}{'fp32':>9}{'tf32':>9}{'ens K=8':>9}{'ens K=16':>10}")
    for env_name in ("gridworld", "cartpole", "mountaincar", "acrobot"):
        cfg, env, data = setup(env_name, small)
        for method in ("td", "rg"):
            row = []
            for tf32 in (False, True):
                torch.backends.cuda.matmul.allow_tf32 = tf32
                row.append(1 / timed(cuda, cfg, env, data, method, args.time_steps))
            torch.backends.cuda.matmul.allow_tf32 = False
            for k in (8, 16):
                try:
                    row.append(1 / timed(cuda, cfg, env, data, method, args.time_steps, k))
                except torch.cuda.OutOfMemoryError:
                    row.append(float("nan"))
            print(
                f"  {env_name:<12}{method:<5}{len(data.states):>7}"
                + "".join(f"{v:>9.1f}" for v in row[:3])
                + f"{row[3]:>10.1f}"
            )
    steps = {"gridworld": 30000, "cartpole": 50000, "mountaincar": 50000, "acrobot": 50000}
    print("\n  paper runs: seconds per trial = steps / (trial-steps/s) above;", steps)
    stacked_study(cuda, args, small)
    return 0 if ok else 1


def stacked_study(device: torch.device, args: argparse.Namespace, small: tuple[str, ...]) -> None:
    """`make paper-gridworld device=cuda`'s cost: each method's 80 paper-scale Grid World
    trials as one stacked job (`trials=80`), from timed steps of that stack."""
    k = 8 if args.smoke else 80
    cfg, env, data = setup("gridworld", small)
    print(f"\n3. paper-scale Grid World study stacked: K={k} trials per method, one job each")
    total = 0.0
    for method in ("td", "rg"):
        try:
            per = timed(device, cfg, env, data, method, args.time_steps, k) * k  # one stack step
        except torch.cuda.OutOfMemoryError:
            print(f"  {method:<4} K={k}: out of memory")
            continue
        job = per * cfg.train.steps
        total += job
        print(f"  {method:<4} {per * 1e3:8.2f} ms a stacked step, {job / 60:7.1f} min a job")
    print(f"  both methods' {2 * k} runs, one job after the other: {total / 60:.1f} min")


if __name__ == "__main__":
    sys.exit(main())
