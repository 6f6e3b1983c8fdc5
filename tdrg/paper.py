"""Every experiment of the paper in one command: `python -m tdrg.paper --scale quick|mid|paper`.

Runs each `conf/experiment/` preset as a real Hydra sweep (`python -m tdrg.train -m
+experiment=<name> scale=<scale>`) into one store, in the paper's order. Rerunning skips the
experiments whose runs are already FINISHED for this code version and scale, so a killed suite
resumes where it stopped. `--seed-base N` runs every preset on seeds N … N + trials − 1
(held-out seeds: a base no preset was tuned on). At a scale only some envs have (mid: offline
Cart Pole) the experiments without a preset there are skipped, and named. `--estimate` prints
the cost model's FLOPs and hours per experiment (3·F·U per full-batch step,
docs/performance.md) on the detected device and stops.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tdrg import catalog
from tdrg.catalog import EXPERIMENTS, RUNNABLE


@dataclass(frozen=True)
class Plan:
    """One experiment as the sweep will run it."""

    name: str
    jobs: int
    trials: int
    runs: int
    cfg: Any
    """The composed config of its first job (what the cost model reads)."""


def plan(name: str, scale: str, overrides: list[str]) -> Plan:
    """Compose the experiment's first job and count its jobs and runs."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from tdrg.config import register, to_config
    from tdrg.run.progress import count_jobs, sweep_overrides
    from tdrg.train import CONF_DIR

    register()
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        d = compose(
            config_name="config",
            overrides=[f"+experiment={name}", f"scale={scale}", *overrides],
            return_hydra_config=True,
        )
    params = OmegaConf.to_container(d.hydra.sweeper.params, resolve=True) or {}
    sweep = sweep_overrides(params, overrides)
    jobs = count_jobs(sweep) or 1
    first = [o.split("=", 1)[0] + "=" + _first_value(o) for o in sweep]
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = to_config(
            compose(
                config_name="config", overrides=[f"+experiment={name}", f"scale={scale}", *first]
            )
        )
    runs = jobs * cfg.trials * (2 if cfg.then.method else 1)
    return Plan(name, jobs, cfg.trials, runs, cfg)


def _first_value(override: str) -> str:
    """The first value of a sweep override (`method=td,rg` → td; `seed=range(0,8,1)` → 0)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    (o,) = OverridesParser.create().parse_overrides([override])
    if not o.is_sweep_override():
        return override.split("=", 1)[1]
    return str(next(iter(o.sweep_string_iterator())))


def finished_runs(uri: str, name: str, scale: str, code: str, seed_base: int = 0) -> int:
    """FINISHED runs of experiment `name` at `scale` and seed base of this code version."""
    import mlflow

    from tdrg.tracking import TAG_EXPERIMENT, open_store
    from tdrg.tracking.names import TAG_CODE_VERSION, TAG_SEED_BASE

    client = open_store(uri)
    exps = [e.experiment_id for e in client.search_experiments()]
    if not exps:
        return 0
    mlflow.set_tracking_uri(uri)
    query = (
        f"tags.`{TAG_EXPERIMENT}` = '{name}' and tags.`tdrg.scale` = '{scale}' "
        f"and tags.`{TAG_CODE_VERSION}` = '{code}' and attributes.status = 'FINISHED' "
        f"and tags.`{TAG_SEED_BASE}` = '{seed_base}'"
    )
    return len(mlflow.search_runs(experiment_ids=exps, filter_string=query))


def cost(p: Plan) -> tuple[float, int]:
    """Training FLOPs of one run of the plan (3·F·U per step offline, 3·F·2B online) and U."""
    from tdrg.data.transitions import distinct
    from tdrg.run.registry import dataset, make_env

    cfg = p.cfg
    env = make_env(cfg.env)
    widths = [env.feature_dim, *cfg.train.hidden, env.n_actions]
    f = sum(2 * a * b for a, b in zip(widths[:-1], widths[1:], strict=True))
    if cfg.setting.name == "offline":
        rows = len(distinct(dataset(env, cfg.data)).states)
    else:
        rows = 2 * cfg.setting.batch_size
    second = (cfg.then.steps or cfg.train.steps) if cfg.then.method else 0
    steps = cfg.train.steps + second
    return 3.0 * f * rows * steps, rows


def device_flops(device: str) -> tuple[str, float]:
    """The detected device and its measured fp32 matmul throughput (FLOP/s)."""
    import torch

    use_cuda = device == "cuda" or (device == "auto" and torch.cuda.is_available())
    dev = torch.device("cuda" if use_cuda else "cpu")
    n = 4096 if use_cuda else 1024
    a = torch.randn(n, n, device=dev)
    b = torch.randn(n, n, device=dev)
    sync = torch.cuda.synchronize if use_cuda else (lambda: None)
    a @ b
    sync()
    best = math.inf
    for _ in range(5):
        t = time.perf_counter()
        a @ b
        sync()
        best = min(best, time.perf_counter() - t)
    name = torch.cuda.get_device_name(0) if use_cuda else f"CPU ({torch.get_num_threads()} threads)"
    return name, 2 * n**3 / best


EFFICIENCY = 0.5
"""Assumed fraction of the matmul peak a training step reaches (docs/performance.md measures
1.3-1.5x the floor for paper-size steps on the CPU, i.e. about 0.7; 0.5 leaves room)."""


def estimate(plans: list[Plan], device: str, stack: bool = False) -> None:
    """The cost table; every dataset is built (its progress bar shown) before the table is
    printed, so no bar lands inside it. Stacked (--stack), the same FLOPs run as one job per
    cell; the table says so, and how many jobs that is."""
    costs = [cost(p) for p in plans]
    name, peak = device_flops(device)
    print(f"estimate on {name}: fp32 matmul {peak / 1e12:.2f} TFLOP/s, {EFFICIENCY:.0%} of it")
    print(f"{'experiment':<22}{'runs':>6}{'rows U':>8}{'TFLOP/run':>11}{'hours':>8}")
    total = 0.0
    for p, (flops, rows) in zip(plans, costs, strict=True):
        hours = p.runs * flops / (peak * EFFICIENCY) / 3600
        total += hours
        print(f"{p.name:<22}{p.runs:>6}{rows:>8}{flops / 1e12:>11.1f}{hours:>8.2f}")
    if not stack:
        print(f"{'total':<22}{'':>25}{total:>8.2f} h (one run at a time; parallel jobs divide it)")
        return
    jobs = sum(catalog.jobs_per_trial(p.name) or 1 for p in plans)  # all of a cell's trials in one
    print(
        f"{'total':<22}{'':>25}{total:>8.2f} h of FLOPs at {EFFICIENCY:.0%} of the peak, in {jobs} "
        "stacked jobs (each cell's trials as one job; the stacked step's real efficiency on this "
        "device is what benchmarks/gpu_check.py measures)"
    )


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    from tdrg.config import SCALES

    ap.add_argument("--scale", default="quick", choices=SCALES)
    ap.add_argument(
        "--only",
        default="",
        help="a comma-separated subset, run in the catalog's order; a preset beyond the paper "
        "(baird_target, gridworld_slip, …) runs only when named here",
    )
    ap.add_argument("--estimate", action="store_true", help="print the cost estimate and stop")
    ap.add_argument(
        "--manifest",
        action="store_true",
        help="write conf/presets.json, every preset composed (what the report matches), and stop",
    )
    ap.add_argument(
        "--stack",
        action="store_true",
        help="train all trials of a config as one stacked job (trials=N; for a GPU)",
    )
    ap.add_argument(
        "--seed-base",
        type=int,
        default=None,
        metavar="N",
        help="run every preset on seeds N ... N+trials-1 (default: each preset's own base)",
    )
    ap.add_argument(
        "--study",
        metavar="NAME",
        help="run the confirmatory study NAME exactly as declared (python -m tdrg.report "
        "--declare NAME ...): its scale, experiments and seeds, its runs tagged tdrg.study",
    )
    ap.add_argument(
        "--results",
        metavar="DIR",
        type=Path,
        help="with --study: the study's committed results (docs/results/NAME): restore its plan "
        "into a store that lost it, and train only the runs runs.csv has not FINISHED",
    )
    ap.add_argument("overrides", nargs="*", help="Hydra overrides for every experiment")
    return ap


def _error(message: str) -> int:
    print(f"tdrg.paper: error: {message}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.manifest:
        from tdrg.run import manifest

        print(f"tdrg.paper: wrote {manifest.write()}")
        return 0
    why = _seed_base_args(args) or _study_args(args)
    if why:
        return _error(why)
    if args.remaining == []:
        return 0  # --results: the committed table holds every run of the plan
    import torch

    only = [n for n in args.only.split(",") if n]
    unknown = sorted(set(only) - set(RUNNABLE))
    if unknown:
        return _error(f"unknown experiment {unknown[0]!r}; choose from {', '.join(RUNNABLE)}")
    names = [n for n in RUNNABLE if n in only] if only else list(EXPERIMENTS)
    plans, why = _plans(names, args.scale, args.overrides, bool(only))
    if why:
        return _error(why)
    devices = [o.split("=", 1)[1] for o in args.overrides if o.startswith("device=")]
    device = devices[-1] if devices else "auto"  # Hydra's rule: the last override wins
    if device == "cuda" and not torch.cuda.is_available():
        return _error(
            "device=cuda but no CUDA device is available here; "
            "pass device=cpu (or device=auto) to run or estimate on this machine"
        )
    if args.scale == "paper" or args.estimate:
        estimate(plans, device, args.stack)
        if args.estimate:
            return 0
    return _run_all(plans, args)


STUDY_OVERRIDES = ("tracking.", "checkpoint.", "hydra", "device=", "threads=", "train.progress=")
"""What a study's command may add: where it runs and logs, never what defines its numbers."""


def _seed_base_args(args: argparse.Namespace) -> str:
    """--seed-base as its override; the reason it cannot be, or ""."""
    if args.seed_base is None:
        return ""
    if args.seed_base < 0:
        return f"--seed-base must be non-negative, got {args.seed_base}"
    args.overrides = [f"experiment.seed_base={args.seed_base}", *args.overrides]
    return ""


def _study_args(args: argparse.Namespace) -> str:
    """The reason --study/--results cannot run as given, or "" (args set from the plan)."""
    args.remaining = None
    if args.results is not None and not args.study:
        return "--results continues a study: name it with --study NAME"
    return _from_study(args) if args.study else ""


def _from_study(args: argparse.Namespace) -> str:
    """Set scale, experiments and seeds from the declared plan; the reason it cannot run, or ""."""
    from tdrg.config import DEFAULT_STORE_URI
    from tdrg.identity import code_version
    from tdrg.tracking import TrackingError, committed, open_store, studies

    bad = [o for o in args.overrides if not o.startswith(STUDY_OVERRIDES)]
    if bad or args.only or args.seed_base is not None:
        return (
            f"--study runs its plan as declared: drop {' '.join(bad) or '--only/--seed-base'} "
            f"(allowed: {', '.join(STUDY_OVERRIDES)})"
        )
    uris = [o.split("=", 1)[1] for o in args.overrides if o.startswith("tracking.uri=")]
    try:
        client = open_store(uris[-1] if uris else DEFAULT_STORE_URI)
        if args.results is not None:
            line = committed.restore(client, args.results, args.study)
            if line:
                print(f"tdrg.paper: {line}")
        plan = studies.load(client, args.study)
    except (TrackingError, committed.CommittedError) as e:
        return str(e)
    if plan is None:
        return (
            f"no study {args.study!r} is declared in this store: declare it first "
            f"(python -m tdrg.report --declare {args.study} --scale S --only E --seed-base B)"
        )
    if args.results is not None:
        try:
            args.remaining = _left(args, plan)
        except committed.CommittedError as e:
            return str(e)
        if not args.remaining:
            return ""  # a finished study needs no checkout of its code to say so
    if plan["code_version"] != code_version():
        at = plan.get("commit", "").removesuffix("+dirty")
        where = (
            f"resume it from a checkout of {at} (git worktree add DIR {at}, then run there)"
            if at and at != "unknown"
            else "resume it from a checkout of the code it was declared with"
        )
        return (
            f"study {args.study!r} was declared for code {plan['code_version']}; this is "
            f"{code_version()}: {where}, or declare a new study for this code"
        )
    args.scale = plan["scale"]
    args.only = ",".join(e["experiment"] for e in plan["experiments"])
    trials = {e["trials"] for e in plan["experiments"]}
    args.overrides = [
        f"experiment.seed_base={plan['seed_base']}",
        f"experiment.study={args.study}",
        *([f"experiment.trials.{plan['scale']}={trials.pop()}"] if len(trials) == 1 else []),
        *args.overrides,
    ]
    return ""


def _left(args: argparse.Namespace, plan: dict[str, Any]) -> list[tuple[str, str, list[int]]]:
    """The (experiment, methods, seeds) cells of `plan` that the committed table under
    --results has not FINISHED, said in one line."""
    from tdrg.tracking import committed

    done = committed.finished(args.results, plan["code_version"])
    left = committed.remaining(plan, done)
    held = sum(sum(by_seed.values()) for by_seed in done.values())
    cells = sum(len(seeds) * len(m.split(",")) for _, m, seeds in left)
    table = f"{args.results}/runs.csv"
    print(
        f"tdrg.paper: {table} holds every run of study {args.study!r} FINISHED (code "
        f"{plan['code_version']}): nothing to train"
        if not left
        else f"tdrg.paper: {table} holds {held} FINISHED runs of code {plan['code_version']}; "
        f"{cells} (seed, method) cells left to train"
    )
    return left


def _plans(
    names: list[str], scale: str, overrides: list[str], only: bool
) -> tuple[list[Plan], str]:
    """The plans of the named experiments and "", or the one-line reason none can run. An
    experiment without a preset at this scale is skipped (named), or refused where `--only`
    asked for it."""
    from hydra.errors import MissingConfigException

    from tdrg.config import ConfigError
    from tdrg.train import one_line

    plans, skipped = [], []
    try:
        for n in names:
            try:
                plans.append(plan(n, scale, overrides))
            except MissingConfigException as e:
                if not (e.missing_cfg_file or "").startswith("preset/"):
                    raise
                skipped.append(n)
    except (ConfigError, MissingConfigException) as e:
        return [], one_line(e)
    if skipped and (only or not plans):
        return [], f"no {scale} preset for {', '.join(skipped)}"
    if skipped:
        print(f"tdrg.paper: no {scale} preset for {', '.join(skipped)}: skipped")
    return plans, ""


def _stopped(rc: int) -> bool:
    """Whether a sweep's exit status says a signal stopped it (tdrg.train: 128 + signal)."""
    return rc < 0 or rc > 128


def _sweeps(commands: list[list[str]]) -> int:
    """Run each sweep in turn, the next one after a failed one too (its cells are others);
    the first non-zero exit status. A sweep stopped by a signal stops the rest."""
    rc = 0
    for c in commands:
        got = subprocess.call(c)
        rc = rc or got
        if _stopped(got):
            return got
    return rc


def _run_all(plans: list[Plan], args: argparse.Namespace) -> int:
    """Each experiment not yet FINISHED for this code version, as one sweep; a line each."""
    from tdrg.identity import code_version
    from tdrg.tracking import TrackingError

    uri = plans[0].cfg.tracking.uri
    code = code_version()
    # the ETA weighs each experiment by the cost model's FLOPs, not by its count of runs
    work = {p.name: p.runs * cost(p)[0] for p in plans}
    total = sum(work.values())
    done_work, failed = 0.0, []
    t0 = time.time()
    for i, p in enumerate(plans, 1):
        try:
            have = finished_runs(uri, p.name, args.scale, code, p.cfg.experiment.seed_base)
        except TrackingError as e:
            return _error(str(e))
        head = f"[{i}/{len(plans)}] {p.name}: {p.runs} runs ({p.jobs} jobs x {p.trials} trials, "
        head += f"{seed_range(p.cfg, args.scale)})"
        if have >= p.runs:
            print(f"{head}: already FINISHED for code {code} at {args.scale} scale, skipped")
            total -= work[p.name]
            continue
        commands = _commands(p, args)
        if not commands:
            print(f"{head}: every run FINISHED in {args.results}/runs.csv, skipped")
            total -= work[p.name]
            continue
        print(f"{head} ...", flush=True)
        t = time.time()
        rc = _sweeps(commands)
        done_work += work[p.name]
        elapsed = time.time() - t0
        eta = elapsed / done_work * (total - done_work) if done_work else math.nan
        status = "done" if rc == 0 else f"FAILED (exit {rc})"
        print(
            f"{head}: {status} in {(time.time() - t) / 60:.1f} min | "
            f"{elapsed / 60:.1f} min elapsed, ETA {eta / 60:.1f} min",
            flush=True,
        )
        if rc != 0:
            failed.append(p.name)
        if _stopped(rc):  # a signal stopped the sweep: it stops the whole command too
            return rc
    tail = f"; failed: {', '.join(failed)}" if failed else ""
    minutes = (time.time() - t0) / 60
    ok = len(plans) - len(failed)
    print(f"tdrg.paper: {ok} of {len(plans)} experiments complete in {minutes:.1f} min{tail}")
    return 1 if failed else 0


def seed_range(cfg: Any, scale: str) -> str:
    """'seeds 10-17': the seeds an experiment's sweep trains at this scale."""
    base = cfg.experiment.seed_base
    return f"seeds {base}-{base + cfg.experiment.trials[scale] - 1}"


def _commands(p: Plan, args: argparse.Namespace) -> list[list[str]]:
    """The experiment's sweep; with --results, one sweep per set of methods over the seeds
    the committed table still lacks (none when it lacks none). With --stack too, one stacked
    job per run of consecutive seeds (`seed=A trials=N` trains seeds A..A+N-1), so no seed
    outside those left is trained."""
    if args.remaining is None:
        return [_command(p, args)]
    out = []
    for e, m, seeds in args.remaining:
        if e != p.name:
            continue
        if not args.stack:
            out.append(_command(p, args, [f"method={m}", f"seed={','.join(map(str, seeds))}"]))
            continue
        for first, n in consecutive(seeds):
            out.append(_command(p, args, [f"method={m}", f"seed={first}"], trials=n))
    return out


def consecutive(seeds: list[int]) -> list[tuple[int, int]]:
    """`seeds` as runs of consecutive values, (first, length) each: [3, 4, 5, 9] → [(3, 3),
    (9, 1)]."""
    out: list[tuple[int, int]] = []
    for s in sorted(set(seeds)):
        if out and s == out[-1][0] + out[-1][1]:
            out[-1] = (out[-1][0], out[-1][1] + 1)
        else:
            out.append((s, 1))
    return out


def _command(
    p: Plan, args: argparse.Namespace, cells: list[str] | None = None, trials: int | None = None
) -> list[str]:
    """The sweep of one experiment: `python -m tdrg.train -m +experiment=... scale=...`; with
    --stack, its trials as one stacked job (`trials` of them, default the preset's count)."""
    n = trials if trials is not None else p.cfg.experiment.trials[args.scale]
    extra = [f"trials={n}"] if args.stack else []
    return [
        sys.executable,
        "-m",
        "tdrg.train",
        "-m",
        f"+experiment={p.name}",
        f"scale={args.scale}",
        *extra,
        *args.overrides,
        *(cells or []),
    ]


if __name__ == "__main__":
    sys.exit(main())
