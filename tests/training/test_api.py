"""The training API without tracking: offline, stacked and online from a config, history back."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import pytest
import torch

from tdrg.config import Config, EnvConfig, EvalConfig, SettingConfig, TrainConfig
from tdrg.data.grid_dataset import grid_dataset
from tdrg.data.transitions import distinct
from tdrg.envs.gridworld import GridWorld
from tdrg.training import api
from tdrg.training.gradients import method_weights
from tdrg.training.loop import fit
from tdrg.training.offline import OfflineLearner, OfflineProblem
from tdrg.training.qnet import build_qnet
from tests.training.helpers import CallbackHooks

CPU = torch.device("cpu")


def config(**kw) -> Config:
    train = TrainConfig(
        steps=60,
        lr=1e-2,
        lr_decay=0.5,
        lr_decay_every=20,
        log_every=10,
        hidden=[16],
        progress=False,
    )
    env = EnvConfig(name="gridworld", gamma=0.95)
    return replace(Config(env=env, train=train, eval=EvalConfig(every=0), gamma=0.95), **kw)


def test_offline_history_is_the_loops_own_numbers_lr_schedule_included() -> None:
    torch.set_num_threads(1)
    env = GridWorld()
    t = grid_dataset(env)
    cfg = config()
    history = api.train_config(cfg, env, t)
    # the same run, built by hand from the parts
    net = build_qnet(env.feature_dim, [16], env.n_actions, 0, torch.float32)
    problem = OfflineProblem.build(distinct(t), env, cfg.gamma, "bootstrap", CPU, torch.float32)
    learner = OfflineLearner([net], problem, method_weights("td"), cfg.train, CPU)
    logs: list = []
    (final,) = fit(
        learner, cfg.train, CallbackHooks(on_log=lambda *a: logs.append(a)), 0, progress=False
    )
    assert history.finals == [final]
    assert [(s, v["loss"], v["lr"]) for s, v in history.logs[0]] == logs
    lrs = {s: v["lr"] for s, v in history.logs[0]}
    assert lrs[0] == 1e-2 and lrs[20] == 5e-3 and lrs[40] == 2.5e-3  # the StepLR schedule


def test_stacked_trials_give_one_history_per_member() -> None:
    env = GridWorld()
    history = api.train_config(
        config(trials=3, method=replace(Config().method, name="rg")), env, grid_dataset(env)
    )
    assert len(history.finals) == 3 and len(history.logs) == 3
    assert all(isinstance(f, float) for f in history.finals)
    assert len(set(history.finals)) == 3  # three seeds, three nets
    assert [s for s, _ in history.logs[0]] == [0, 10, 20, 30, 40, 50, 60]


def test_online_trains_one_by_one_with_behaviour_extras() -> None:
    env = GridWorld()
    setting = SettingConfig(name="online", batch_size=8, buffer_size=200, warmup=20)
    seen: list = []
    history = api.train_config(config(setting=setting, trials=2), env, on_learner=seen.append)
    assert len(seen) == 2 and all(not learner.fixed_data for learner in seen)
    assert len(history.finals) == 2
    assert {"env_steps", "episodes", "buffer_fill"} <= set(history.logs[0][-1][1])


def test_offline_needs_its_transitions() -> None:
    with pytest.raises(AssertionError, match="transitions"):
        api.make_learner(config(), GridWorld(), api.build_nets(config(), GridWorld(), [0]))


def test_training_through_the_api_never_imports_mlflow() -> None:
    code = (
        "import sys; from dataclasses import replace\n"
        "from tdrg.config import Config, EnvConfig, TrainConfig\n"
        "from tdrg.data.grid_dataset import grid_dataset\n"
        "from tdrg.envs.gridworld import GridWorld\n"
        "from tdrg.training import api\n"
        "train = TrainConfig(steps=5, lr=1e-3, lr_decay=1.0, lr_decay_every=5, hidden=[4])\n"
        "cfg = Config(env=EnvConfig(name='gridworld', gamma=0.9), train=train, gamma=0.9)\n"
        "h = api.train_config(cfg, GridWorld(), grid_dataset(GridWorld()))\n"
        "assert len(h.finals) == 1\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'mlflow'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]"
