"""Adding an env is one module: a toy chain registered here alone trains end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from tdrg.config import Config, EnvConfig, EvalConfig, TrackingConfig, TrainConfig, validate
from tdrg.data.transitions import Transitions
from tdrg.run import registry
from tdrg.run.job import run
from tdrg.run.registry import env_names, register_env


class Chain:
    """Cells 0 - 1 - 2; action 1 moves right, 0 left; cell 2 is the goal (+1), steps cost 0.1."""

    name = "chain"
    n_actions = 2
    state_dim = 1
    feature_dim = 3
    default_gamma = 0.9
    step_reward = -0.1
    horizon = 10
    objective = "goal"

    def features(self, states: np.ndarray) -> np.ndarray:
        return np.eye(3, dtype=np.float32)[np.asarray(states).reshape(-1).astype(int)]

    def simulate(self, states, actions):
        s = np.asarray(states).reshape(-1).astype(int)
        nxt = np.where(s == 2, 2, np.clip(s + np.where(np.asarray(actions) == 1, 1, -1), 0, 2))
        term = nxt == 2
        return nxt.reshape(-1, 1).astype(np.float64), np.where(term, 1.0, -0.1), term

    def make(self):
        raise NotImplementedError("offline only")

    def eval_starts(self, n_episodes: int, seed: int) -> np.ndarray:
        return np.zeros((n_episodes, 1))

    def success(self, final_states, terminated, lengths, horizon) -> np.ndarray:
        return np.asarray(terminated, dtype=bool)

    def dataset(self, data) -> Transitions:
        s = np.repeat([0.0, 1.0], 2).reshape(-1, 1)
        a = np.tile([0, 1], 2)
        nxt, r, term = self.simulate(s, a)
        n = len(a)
        return Transitions(s, a, r, nxt, term, np.zeros(n, bool), np.zeros(n, np.int64))


def test_a_registered_toy_env_trains_end_to_end(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(registry, "_ENTRIES", dict(registry._ENTRIES))  # this test alone
    register_env("chain", lambda cfg: Chain(), dataset=lambda env, data: env.dataset(data))
    assert "chain" in env_names()
    cfg = validate(
        Config(
            env=EnvConfig(name="chain", gamma=0.9),
            train=TrainConfig(
                steps=300, lr=1e-2, lr_decay=1.0, lr_decay_every=100, hidden=[16], progress=False
            ),
            eval=EvalConfig(every=100, episodes=2, alphas=[0.0, 0.1], draws=1),
            tracking=TrackingConfig(
                uri=f"sqlite:///{tmp_path}/mlflow.db", artifact_root=str(tmp_path / "artifacts")
            ),
            gamma=0.9,
        )
    )
    (summary,) = run(cfg, progress=False)
    assert summary["name"] == "td-s0"
    assert summary["final_reward"] == pytest.approx(0.9)  # right (-0.1), right: the goal (+1)
    assert summary["regime"] == "good"
    r = MlflowClient(cfg.tracking.uri).get_run(summary["run_id"])
    assert r.info.status == "FINISHED" and r.data.params["data.size"] == "4"
    assert r.data.metrics["final/success_rate"] == 1.0
    assert r.data.metrics["eval/V_pT"] > 0.5  # V(1) -> 1, far above the threshold -1
