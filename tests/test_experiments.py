"""The paper's experiments as presets: composed values match the protocol; each runs end to end."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf, open_dict

from tdrg.catalog import BEYOND_EXPERIMENTS, EXPERIMENTS, STUDIES
from tdrg.config import register, to_config
from tdrg.paper import plan
from tdrg.report import claims
from tdrg.run.job import run
from tdrg.train import CONF_DIR
from tests import forkrun
from tests.test_train_cli import cli, runs_in

register()

# (experiment) -> what the protocol fixes at scale=paper (../shared/spec/paper-protocol.md)
PAPER = {
    "td_vs_rg_gridworld": dict(
        env="gridworld", gamma=0.95, lr=1e-4, decay=(0.85, 3000), steps=30000, trials=80
    ),
    "td_vs_rg_cartpole": dict(
        env="cartpole", gamma=0.87, lr=1e-5, decay=(0.75, 3000), steps=50000, trials=10
    ),
    "td_vs_rg_mountaincar": dict(
        env="mountaincar", gamma=0.93, lr=1e-5, decay=(0.75, 3000), steps=50000, trials=10
    ),
    "td_vs_rg_acrobot": dict(
        env="acrobot", gamma=0.98, lr=1e-5, decay=(0.75, 3000), steps=50000, trials=10
    ),
    "gridworld_gamma085": dict(
        env="gridworld", gamma=0.85, lr=1e-3, decay=(0.85, 3000), steps=30000
    ),
    "gridworld_online": dict(
        env="gridworld", gamma=0.95, lr=5e-4, setting="online", batch=16, buffer=30000, eps=0.2
    ),
    "rg_then_td": dict(env="gridworld", gamma=0.95, lr=1e-4, method="rg", then=("td", 30000)),
    "cartpole_gamma08": dict(env="cartpole", gamma=0.8, lr=1e-5, steps=50000, trials=10),
    "cartpole_online": dict(
        env="cartpole", gamma=0.87, setting="online", batch=1024, buffer=50000, eps=0.2, trials=20
    ),
    "bsg_gridworld": dict(env="gridworld", gamma=0.95, lr=1e-6, decay=(0.65, 3000), method="bsg"),
}
WIDTH = [512, 1024, 1024]


def composed(name: str, scale: str, *overrides: str):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        d = compose(
            config_name="config",
            overrides=[f"+experiment={name}", f"scale={scale}", *overrides],
            return_hydra_config=True,
        )
    params = OmegaConf.to_container(d.hydra.sweeper.params, resolve=True)
    with open_dict(d):
        del d["hydra"]
    return to_config(d), params


def test_every_experiment_has_a_preset_and_the_paper_order_lists_them_all() -> None:
    files = {p.stem for p in (Path(CONF_DIR) / "experiment").glob("*.yaml")}
    assert files == set(EXPERIMENTS) | set(STUDIES) | set(BEYOND_EXPERIMENTS)
    assert set(EXPERIMENTS) == set(PAPER) and not set(STUDIES) & set(EXPERIMENTS)


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_paper_scale_is_the_protocol(name: str) -> None:
    cfg, params = composed(name, "paper")
    want = PAPER[name]
    assert cfg.experiment.name == name
    assert cfg.env.name == want["env"] and cfg.gamma == pytest.approx(want["gamma"])
    assert list(cfg.train.hidden) == WIDTH
    if "lr" in want:
        assert cfg.train.lr == pytest.approx(want["lr"])
    if "decay" in want:
        assert (cfg.train.lr_decay, cfg.train.lr_decay_every) == want["decay"]
    if "steps" in want:
        assert cfg.train.steps == want["steps"]
    if "trials" in want:
        assert cfg.experiment.trials["paper"] == want["trials"]
    assert cfg.setting.name == want.get("setting", "offline")
    if cfg.setting.name == "online":
        s = cfg.setting
        assert (s.batch_size, s.buffer_size, s.epsilon) == (
            want["batch"],
            want["buffer"],
            want["eps"],
        )
    if "then" in want:
        assert (cfg.then.method, cfg.then.steps) == want["then"]
    if name == "td_vs_rg_acrobot":
        assert cfg.data.exact_math  # the paper's 13771 samples
    methods = {cfg.method.name} if "method" not in params else set(params["method"].split(","))
    assert methods == ({want["method"]} if "method" in want else {"td", "rg"})
    base = cfg.experiment.seed_base
    assert params["seed"] == f"range({base},{base + cfg.experiment.trials['paper']},1)"


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_quick_trials_say_why_and_one_override_restores_the_papers(name: str) -> None:
    quick, _ = composed(name, "quick")
    assert quick.experiment.trials["quick"] > 0 and quick.experiment.trials_reason
    n, base = quick.experiment.trials["paper"], quick.experiment.seed_base
    _, params = composed(name, "quick", f"experiment.trials.quick={n}")
    assert params["seed"] == f"range({base},{base + n},1)"
    stacked, params = composed(name, "quick", "trials=4")
    assert stacked.trials == 4 and params["seed"].endswith(",4)")


def test_bsg_alone_carries_its_own_schedule_at_every_scale() -> None:
    for scale in ("quick", "paper"):
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = to_config(
                compose(config_name="config", overrides=["method=bsg", f"scale={scale}"])
            )
        assert (cfg.train.lr, cfg.train.lr_decay, cfg.train.lr_decay_every) == (1e-6, 0.65, 3000)
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            cfg = to_config(
                compose(config_name="config", overrides=["method=bsg", "train.lr=3e-6"])
            )
        assert cfg.train.lr == 3e-6  # the command line still wins


def test_every_claim_names_a_known_experiment() -> None:
    for c in claims.load():
        assert c.experiment in (*EXPERIMENTS, *BEYOND_EXPERIMENTS), c.id


def test_plan_counts_jobs_and_runs() -> None:
    p = plan("td_vs_rg_gridworld", "quick", [])
    n = p.cfg.experiment.trials["quick"]
    assert (p.jobs, p.trials, p.runs) == (2 * n, 1, 2 * n)
    p = plan("rg_then_td", "paper", ["trials=5"])
    assert (p.jobs, p.trials, p.runs) == (2, 5, 20)


TINY = [
    "train.steps=30",
    "train.hidden=[16,16]",
    "train.log_every=10",
    "eval.every=10",
    "eval.draws=1",
    "eval.alphas=[0,0.1]",
    "eval.episodes=2",
    "eval.probe_episodes=3",
    "train.progress=false",
    "hydra/launcher=basic",
    "experiment.trials.quick=1",
]
ONLINE = ["setting.batch_size=8", "setting.warmup=20"]


@pytest.mark.slow
@pytest.mark.parametrize("name", [e for e in EXPERIMENTS if e != "rg_then_td"])
def test_each_experiment_runs_end_to_end_at_a_tiny_size(tmp_path: Path, name: str) -> None:
    """Every job of the preset's sweep (at one trial), composed as the sweeper would, trains
    into the store with the experiment's tag. (The CLI path: the rg_then_td test below.)"""
    extra = ONLINE if "online" in name else []
    store = [f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"tracking.artifact_root={tmp_path}/a"]
    over = [o for o in TINY if not o.startswith("hydra/")] + extra + store
    _, params = composed(name, "quick", *over)
    methods = params.get("method", "").split(",") if "method" in params else [None]
    for method in methods:
        cfg, _ = composed(name, "quick", *over, "seed=0", *([f"method={method}"] if method else []))
        (summary,) = run(cfg, progress=False)
        r = MlflowClient(cfg.tracking.uri).get_run(summary["run_id"])
        assert r.info.status == "FINISHED"
        assert r.data.tags["tdrg.experiment"] == name
        assert r.data.params["method.name"] == (method or cfg.method.name)


@pytest.mark.slow
def test_rg_then_td_continues_from_the_rg_models_through_the_loss_spike(tmp_path: Path) -> None:
    """The TD stage starts from each RG run's final parameters (fingerprints match), with a
    fresh Adam, and RG's near-zero loss does not make the guard stop TD's jump."""
    res = cli(
        tmp_path,
        "-m",
        "+experiment=rg_then_td",
        *TINY[:-1],
        "experiment.trials.quick=2",
        "train.steps=300",
        "then.steps=30",
        "train.lr=1e-3",
    )
    assert res.returncode == 0, res.stderr[-3000:]
    runs = {r.info.run_name: r for r in runs_in(tmp_path)}
    assert sorted(runs) == [
        "rg-s0",
        "rg-s1",
        "td-s0-from-rg",
        "td-s1-from-rg",
    ]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlruns/mlflow.db")
    for seed in (0, 1):
        rg = runs[f"rg-s{seed}"]
        td = runs[f"td-s{seed}-from-rg"]
        assert td.info.status == rg.info.status == "FINISHED"
        assert td.data.tags["tdrg.init_run"] == rg.info.run_id
        final = rg.data.tags["tdrg.final_fingerprint"]
        assert (
            td.data.params["init_fingerprint"] == td.data.params["init.parent_fingerprint"] == final
        )
        assert td.data.params["method.name"] == "td" and td.data.params["train.steps"] == "30"
        rg_loss = client.get_metric_history(rg.info.run_id, "train/loss")[-1].value
        td_loss = [m.value for m in client.get_metric_history(td.info.run_id, "train/loss")]
        assert td_loss[0] == pytest.approx(rg_loss, rel=1e-4)  # the same parameters, same data
        assert td.data.tags["tdrg.experiment"] == "rg_then_td"


@pytest.mark.slow
def test_paper_runner_skips_finished_experiments(tmp_path: Path) -> None:

    args = ["--only", "bsg_gridworld", *TINY]
    first = forkrun.run("tdrg.paper", args, tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    assert "[1/1] bsg_gridworld: 1 runs (1 jobs x 1 trials, seeds 0-0): done" in first.stdout
    again = forkrun.run("tdrg.paper", args, tmp_path)
    assert again.returncode == 0 and "already FINISHED" in again.stdout
    assert len(runs_in(tmp_path)) == 1


def test_paper_on_a_machine_without_cuda_says_so_in_one_line(tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    args = [sys.executable, "-m", "tdrg.paper", "--scale", "paper", "--stack", "device=cuda"]
    env = {**os.environ, "CUDA_VISIBLE_DEVICES": ""}  # no CUDA device, GPU machine or not
    out = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "tdrg.paper: error: device=cuda but no CUDA device is available here; "
        "pass device=cpu (or device=auto) to run or estimate on this machine"
    ]
    assert not (tmp_path / "mlruns").exists()


def test_the_stacked_estimate_counts_one_job_per_cell(capsys) -> None:
    """--stack (`make paper-gridworld device=cuda`): 160 runs as 2 stacked jobs, said so."""
    from tdrg import paper

    argv = ["--scale", "paper", "--only", "td_vs_rg_gridworld", "--estimate", "device=cpu"]
    assert paper.main([*argv, "--stack"]) == 0
    stacked = capsys.readouterr().out
    assert "td_vs_rg_gridworld       160" in stacked and "in 2 stacked jobs" in stacked
    assert paper.main(argv) == 0
    assert "one run at a time" in capsys.readouterr().out


def test_mid_scale_is_offline_cart_pole_trained_longer(capsys) -> None:
    from tdrg import paper

    assert paper.main(["--scale", "mid", "--estimate"]) == 0
    out = capsys.readouterr().out
    ran = [w[0] for line in out.splitlines() if (w := line.split()) and w[0] in EXPERIMENTS]
    assert ran == ["td_vs_rg_cartpole", "cartpole_gamma08"]
    assert "no mid preset for td_vs_rg_gridworld" in out
    quick, mid = (plan("td_vs_rg_cartpole", s, []).cfg for s in ("quick", "mid"))
    assert (mid.train.steps, mid.train.lr_decay_every) == (20000, 1400)
    assert (mid.train.lr, list(mid.train.hidden), mid.env.obs_scale) == (
        quick.train.lr,
        list(quick.train.hidden),
        True,
    )
    assert mid.seed == mid.experiment.seed_base == 10  # past the tuning seeds 0-9
    assert paper.main(["--scale", "mid", "--only", "td_vs_rg_gridworld", "--estimate"]) == 2
    assert "no mid preset for td_vs_rg_gridworld" in capsys.readouterr().err


def test_a_failed_sweep_does_not_skip_the_next_but_a_signal_stops_them(tmp_path: Path) -> None:
    """tdrg.paper's sweeps of one experiment (--results: one per set of methods)."""
    from tdrg import paper

    def touch(name: str, code: str = "") -> list[str]:
        return [sys.executable, "-c", f"open({str(tmp_path / name)!r}, 'w'); {code or 'pass'}"]

    quit_ = "import sys; sys.exit(1)"
    assert paper._sweeps([touch("a", quit_), touch("b")]) == 1
    assert (tmp_path / "b").exists()  # the sweep after the failed one ran
    term = "import os, signal; os.kill(os.getpid(), signal.SIGTERM)"
    assert paper._sweeps([touch("c", term), touch("d")]) == -15
    assert (tmp_path / "c").exists() and not (tmp_path / "d").exists()
    assert paper._stopped(128 + 15) and not paper._stopped(1)
