"""Training speed, side by side in one run: plain PyTorch steps vs tdrg's, per env and scale.

    python benchmarks/train_speed.py [--envs ...] [--scales quick paper] [--steps 5]
                                     [--sweep-trials 16] [--sweep-steps 3000] [--no-sweep]
                                     [--sweep-all 80]

Prints one table of trial-steps per second, achieved GFLOP/s, the ratio to the floor and the
speedup over the strongest plain way; then (unless --no-sweep) times a quick Grid World sweep
end to end through the real CLI under the stock joblib launcher (one job per core, one thread
each) in the plain ways and tdrg's, compares their regime labels and final greedy policies,
and times (--sweep-all) or extrapolates tdrg's way to 80 trials. See docs/performance.md.

two-pass = what the paper's authors' code and CleanRL write: Q over all N states, then all N
  next states (TD's target under no_grad), torch's default Adam, no denormal flushing.
joined = the same, one pass over the 2N rows [s; s'] (fewer, larger matmuls).
tdrg = the product's step (tdrg.training.api): one pass over the U distinct states, fused Adam,
  the lr schedule, denormals flushed.
stackedK = tdrg with K trials stacked (`trials=K`, tdrg.training.stacked), per trial-step.

The floor is the larger of the FLOP floor (3·F·U per step at the measured fp32 matmul peak)
and the memory floor (MEM_BYTES_PER_PARAM bytes per parameter per step at the measured copy
bandwidth: Adam reads p, g, m, v and writes p, m, v, 28 bytes; the forward and the backward
each read the weights once, 8 bytes).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import pandas as pd
import torch
from hydra import compose, initialize_config_dir

from tdrg.config import register, to_config
from tdrg.data.transitions import distinct
from tdrg.run import registry
from tdrg.run.registry import make_env
from tdrg.train import CONF_DIR
from tdrg.training import api
from tdrg.training.qnet import build_qnet

CPU = torch.device("cpu")
MEM_BYTES_PER_PARAM = 28 + 8
"""Per parameter per step: Adam's 7 float32 accesses plus two weight reads (see the docstring)."""


def matmul_peak(n: int = 1536, reps: int = 8) -> float:
    """fp32 GEMM GFLOP/s on this process's threads (best of `reps`)."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    a @ b
    best = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - t)
    return 2 * n**3 / best / 1e9


def copy_bandwidth(mib: int = 256, reps: int = 5) -> float:
    """Memory bandwidth in GB/s on this process's threads: bytes read + written by a copy."""
    a = torch.empty(mib * 2**18)
    b = torch.empty_like(a)
    b.copy_(a)
    best = float("inf")
    for _ in range(reps):
        t = time.perf_counter()
        b.copy_(a)
        best = min(best, time.perf_counter() - t)
    return 2 * a.numel() * 4 / best / 1e9


def n_params(in_dim: int, hidden: list[int], n_actions: int) -> int:
    widths = [in_dim, *hidden, n_actions]
    return sum((a + 1) * b for a, b in zip(widths[:-1], widths[1:], strict=True))


def forward_flops(in_dim: int, hidden: list[int], n_actions: int) -> int:
    widths = [in_dim, *hidden, n_actions]
    return sum(2 * a * b for a, b in zip(widths[:-1], widths[1:], strict=True))


def load(env_name: str, scale: str):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = to_config(
            compose(config_name="config", overrides=[f"env={env_name}", f"scale={scale}"])
        )
    env = make_env(cfg.env)
    return cfg, env, registry.dataset(env, cfg.data)


def time_steps(step, n: int) -> float:
    step()  # warm-up (allocations, kernels)
    t = time.perf_counter()
    for _ in range(n):
        step()
    return (time.perf_counter() - t) / n


def plain_way(cfg, env, t, method: str, n: int, joined: bool = False) -> float:
    torch.set_flush_denormal(False)
    net = build_qnet(env.feature_dim, cfg.train.hidden, env.n_actions, 0, torch.float32)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.train.lr)
    s = torch.as_tensor(env.features(t.states))
    sp = torch.as_tensor(env.features(t.next_states))
    a = torch.as_tensor(t.actions)[:, None]
    r = torch.as_tensor(t.rewards, dtype=torch.float32)
    g = cfg.gamma

    both = torch.cat([s, sp])
    m = len(s)

    def step() -> None:
        if joined:
            out = net(both)
            q = out[:m].gather(1, a).squeeze(1)
            nxt = out[m:].max(1).values
            target = r + g * (nxt.detach() if method == "td" else nxt)
        else:
            q = net(s).gather(1, a).squeeze(1)
            if method == "td":
                with torch.no_grad():
                    target = r + g * net(sp).max(1).values
            else:
                target = r + g * net(sp).max(1).values
        loss = (q - target).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    return time_steps(step, n)


def product_step(cfg, env, t, method: str, k: int = 1):
    """One training step as tdrg takes it (tdrg.training.api): the learner's losses, then one
    Adam and lr-schedule step down their sum."""
    torch.set_flush_denormal(True)
    run = replace(cfg, method=replace(cfg.method, name=method), trials=k)
    nets = api.build_nets(run, env, list(range(k)))
    learner = api.make_learner(run, env, nets, CPU, torch.float32, transitions=t)

    def step() -> None:
        learner.update(learner.losses(0).sum())

    return step


def tdrg_way(cfg, env, t, method: str, n: int) -> float:
    return time_steps(product_step(cfg, env, t, method), n)


def stacked_way(cfg, env, t, method: str, n: int, k: int) -> float:
    """Seconds per trial-step with k stacked trials."""
    return time_steps(product_step(cfg, env, t, method, k), n) / k


def step_table(envs: list[str], scales: list[str], n: int, k: int) -> None:
    torch.set_num_threads(1)
    peak = matmul_peak()
    bw = copy_bandwidth()
    print(f"fp32 matmul peak, 1 thread: {peak:.1f} GFLOP/s (torch {torch.__version__})")
    print(f"copy bandwidth, 1 thread: {bw:.1f} GB/s; memory floor {MEM_BYTES_PER_PARAM} B/param\n")
    head = (
        f"{'env':<12}{'scale':<6}{'meth':<5}{'N':>6}{'U':>6}  {'way':<11}"
        f"{'trial-steps/s':>14}{'GFLOP/s':>9}{'floor':>6}{'x floor':>9}{'speedup':>9}"
    )
    print(head)
    print("-" * len(head))
    for env_name in envs:
        for scale in scales:
            cfg, env, t = load(env_name, scale)
            u = len(distinct(t).states)
            hidden = list(cfg.train.hidden)
            f = forward_flops(env.feature_dim, hidden, env.n_actions)
            flop_floor = 3 * f * u / (peak * 1e9)
            mem_floor = MEM_BYTES_PER_PARAM * n_params(env.feature_dim, hidden, env.n_actions)
            mem_floor /= bw * 1e9
            floor, kind = max((flop_floor, "flop"), (mem_floor, "mem"))
            for method in ("td", "rg"):
                plain_flops = (4 if method == "td" else 6) * f * len(t)
                ways = {
                    "two-pass": (plain_way(cfg, env, t, method, n), plain_flops),
                    "joined": (plain_way(cfg, env, t, method, n, joined=True), 6 * f * len(t)),
                    "tdrg": (tdrg_way(cfg, env, t, method, n), 3 * f * u),
                }
                ways[f"stacked{k}"] = (stacked_way(cfg, env, t, method, n, k), 3 * f * u)
                base = min(ways["two-pass"][0], ways["joined"][0])
                for way, (sec, flops) in ways.items():
                    print(
                        f"{env_name:<12}{scale:<6}{method:<5}{len(t):>6}{u:>6}  {way:<11}"
                        f"{1 / sec:>14.1f}{flops / sec / 1e9:>9.1f}{kind:>6}{sec / floor:>9.2f}"
                        f"{base / sec:>9.2f}"
                    )
            sys.stdout.flush()


PLAIN = {
    "two-pass": ["train.reference=true"],
    "joined": ["train.reference=true", "train.plain_layout=joined"],
}


def sweep(trials: int, steps: int, way: str, cwd: Path) -> float:
    """Wall seconds of a quick Grid World TD+RG sweep through the real CLI (joblib launcher,
    one job per core, one thread each), the plain ways with `train.reference=true`."""
    common = [
        "-m",
        "env=gridworld",
        "method=td,rg",
        f"seed=range({trials})",
        f"train.steps={steps}",
        "train.progress=false",
        "eval.every=500",
    ]
    extra = ["threads=1", *PLAIN.get(way, [])]
    t = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "tdrg.train", *common, *extra],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=os.environ,
    )
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return time.perf_counter() - t


def final_policies(uri: str) -> pd.DataFrame:
    """Per run: name, regime, final reward, phase seconds and the final greedy action of every
    non-terminal cell (from tables/state_values.parquet), as a string like '0312...'."""
    import mlflow
    from mlflow.tracking import MlflowClient

    from tdrg.envs.gridworld import GridWorld
    from tdrg.tracking.names import legacy_metric

    os.environ["MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR"] = "false"
    live = ~GridWorld().terminal_mask
    mlflow.set_tracking_uri(uri)
    client = MlflowClient(uri)
    exps = [e.experiment_id for e in client.search_experiments()]
    runs = mlflow.search_runs(experiment_ids=exps)
    runs = runs[runs["tags.tdrg.git_commit"].notna()]  # the training runs, not the sweep's parent
    runs = runs.rename(
        columns=lambda c: f"metrics.{legacy_metric(c[8:])}" if c[:8] == "metrics." else c
    )
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for _, r in runs.iterrows():
            path = client.download_artifacts(r.run_id, "tables/state_values.parquet", d)
            sv = pd.read_parquet(path)
            last = sv[sv.step == sv.step.max()].sort_values("state")
            greedy = last.greedy.to_numpy()[live]
            rows.append(
                {
                    "run": r["tags.mlflow.runName"],
                    "regime": r["tags.tdrg.regime"],
                    "reward": r["metrics.final_reward"],
                    "policy": "".join(str(int(a)) for a in greedy),
                    "optimal": r["metrics.policy_agreement"] == 1.0,
                    "train_s": r["metrics.train_seconds"],
                    "eval_s": r["metrics.eval_seconds"],
                    "tracking_s": r["metrics.tracking_seconds"],
                }
            )
    return pd.DataFrame(rows).sort_values("run").reset_index(drop=True)


def sweep_table(trials: int, steps: int, all_trials: int) -> None:
    print(f"\nquick Grid World sweep, {trials} trials x TD, RG, {steps} steps each, with tracking")
    results = {}
    with tempfile.TemporaryDirectory() as d:
        for way in (*PLAIN, "tdrg"):
            cwd = Path(d) / way
            cwd.mkdir()
            seconds = sweep(trials, steps, way, cwd)
            results[way] = (seconds, final_policies(f"sqlite:///{cwd}/mlruns/mlflow.db"))
        if all_trials:
            cwd = Path(d) / "all"
            cwd.mkdir()
            t_all = sweep(all_trials, steps, "tdrg", cwd)
    strongest = min(PLAIN, key=lambda w: results[w][0])
    (tp, dp), (tf, df) = results[strongest], results["tdrg"]
    assert dp.run.tolist() == df.run.tolist(), "the sweeps ran different jobs"
    head = f"{'way (joblib, 1 thread/job)':<36}{'wall s':>8}{'speedup':>9}"
    print(f"{head}{'train s/run':>13}{'eval s/run':>12}")
    for way, (sec, runs) in results.items():
        print(
            f"{way:<36}{sec:>8.1f}{tp / sec:>8.2f}x"
            f"{runs.train_s.mean():>13.2f}{runs.eval_s.mean():>12.2f}"
        )
    print(f"  compared with the strongest plain way, {strongest}:")
    n = len(dp)
    print(f"  same regime label: {(dp.regime == df.regime).sum()} of {n} runs")
    same = (dp.policy == df.policy).sum()
    print(f"  same final greedy action in every non-terminal cell: {same} of {n}")
    print(f"  same final reward: {(dp.reward == df.reward).sum()} of {n}")
    both = (dp.policy == df.policy) | (dp.optimal & df.optimal)
    print(f"  same policy or both optimal at every non-terminal cell: {both.sum()} of {n}")
    for i in (~both | (dp.reward != df.reward)).to_numpy().nonzero()[0]:
        a, b = dp.iloc[i], df.iloc[i]
        print(
            f"    differs: {a.run}: plain reward {a.reward:.3g} policy {a.policy}, "
            f"tdrg reward {b.reward:.3g} policy {b.policy}"
        )
    print(
        "  regimes (plain / tdrg): "
        + ", ".join(f"{k} {v}" for k, v in dp.regime.value_counts().items())
        + " / "
        + ", ".join(f"{k} {v}" for k, v in df.regime.value_counts().items())
    )
    if all_trials:
        print(f"  tdrg, {all_trials} trials x TD, RG, measured: {t_all / 60:.1f} min")
    else:
        print(f"  tdrg, 80 trials x 2 methods, extrapolated: ~{tf * 80 / trials / 60:.1f} min")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--envs", nargs="+", default=["gridworld", "cartpole", "mountaincar", "acrobot"])
    p.add_argument("--scales", nargs="+", default=["quick", "paper"])
    p.add_argument("--steps", type=int, default=5, help="timed steps per measurement")
    p.add_argument("--stacked", type=int, default=4, help="trials per stacked program")
    p.add_argument("--sweep-trials", type=int, default=16)
    p.add_argument("--sweep-steps", type=int, default=3000)
    p.add_argument(
        "--sweep-all",
        type=int,
        default=0,
        metavar="TRIALS",
        help="also time the tdrg way on this many trials (80: the paper's Grid World sweep)",
    )
    p.add_argument("--no-sweep", action="store_true")
    p.add_argument("--no-table", action="store_true", help="only the sweep comparison")
    args = p.parse_args()
    register()
    if not args.no_table:
        step_table(args.envs, args.scales, args.steps, args.stacked)
    if not args.no_sweep:
        sweep_table(args.sweep_trials, args.sweep_steps, args.sweep_all)


if __name__ == "__main__":
    main()
