"""Online training: on-policy DQN with experience replay and no target network.

The paper's online experiments (Grid World, Cart Pole): the behaviour policy is ε-greedy on
the network being trained, every gradient step fits a uniform mini-batch from the replay
buffer with the method's Bellman-loss gradient. There is no target network: RG is undefined
with one, and the TD/RG comparison needs both to see the same bootstrap.

Randomness is all in numpy Generators spawned from `seed` (behaviour actions, buffer
sampling) and in the env's own reset RNG (first reset `seed`, later resets `None`, so the
env's generator continues); the network is the caller's. A run is bitwise reproducible for a
given seed, device and torch thread count.
"""

from __future__ import annotations

import inspect
import math
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from tdrg.config import SettingConfig, TrainConfig
from tdrg.data.replay import ReplayBuffer
from tdrg.data.transitions import DistinctStates, Transitions, distinct
from tdrg.envs.base import PaperEnv
from tdrg.training.gradients import MethodWeights, bellman_loss
from tdrg.training.loop import descend, make_optimizer

LOSS_CHUNK = 8192
"""Rows per forward pass of the full-buffer loss (bounds its memory)."""


class EpsilonGreedy:
    """Behaviour policy: a uniform random action (of all A) with probability ε, else argmax Q.

    The greedy action therefore has probability 1 − ε + ε/A. Ties go to the lowest index.
    """

    def __init__(
        self,
        net: nn.Module,
        env: PaperEnv,
        epsilon: float,
        rng: np.random.Generator,
        device: torch.device,
        dtype: torch.dtype,
    ) -> None:
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")
        self.net, self.env, self.epsilon, self.rng = net, env, float(epsilon), rng
        self.device, self.dtype = device, dtype

    def greedy(self, state: np.ndarray) -> int:
        """argmax_a Q(state, a) of the current network."""
        feats = self.env.features(state.reshape(1, -1))
        x = torch.as_tensor(feats, dtype=self.dtype, device=self.device)
        with torch.no_grad():
            return int(self.net(x)[0].argmax().item())

    def __call__(self, state: np.ndarray, epsilon: float | None = None) -> int:
        """One action for `state`; `epsilon` overrides the policy's (1.0: warm-up, all random)."""
        eps = self.epsilon if epsilon is None else epsilon
        if self.rng.random() < eps:
            return int(self.rng.integers(self.env.n_actions))
        return self.greedy(state)


def make_behaviour_env(env: PaperEnv, max_episode_steps: int) -> gym.Env:
    """`env.make()` with a time limit of `max_episode_steps` if > 0 (else the env's default).

    Envs whose `make` takes `max_episode_steps` get it; others get an outer gymnasium
    TimeLimit, which can only shorten their own limit (Cart Pole's is 500).
    """
    if max_episode_steps <= 0:
        return env.make()
    if "max_episode_steps" in inspect.signature(env.make).parameters:
        return env.make(max_episode_steps=max_episode_steps)  # type: ignore[call-arg]
    return gym.wrappers.TimeLimit(env.make(), max_episode_steps=max_episode_steps)


def read_state(env: PaperEnv, gym_env: gym.Env, obs: Any) -> np.ndarray:
    """The PaperEnv state behind a gymnasium env: `get_state` if the env has it, else the obs."""
    get_state = getattr(env, "get_state", None)
    raw = get_state(gym_env) if get_state is not None else obs  # Grid World: obs = cell index
    return np.asarray(raw, dtype=np.float64).reshape(env.state_dim).copy()


class _Actor:
    """Steps the behaviour env, fills the buffer, keeps episode counts and returns."""

    def __init__(
        self,
        env: PaperEnv,
        gym_env: gym.Env,
        buffer: ReplayBuffer,
        policy: EpsilonGreedy,
        seed: int,
    ) -> None:
        self.env, self.gym_env, self.buffer, self.policy = env, gym_env, buffer, policy
        self.steps = 0
        self.episodes = 0  # finished episodes
        self.returns: list[float] = []
        self._ret = 0.0
        self.seed = seed
        self._reset(seed)

    def _reset(self, seed: int | None) -> None:
        unwrapped = self.gym_env.unwrapped
        self._reset_rng = (
            None if seed is not None else unwrapped.np_random.bit_generator.state  # type: ignore[attr-defined]
        )
        self._actions: list[int] = []  # this episode's actions, to restore the env on resume
        obs, _ = self.gym_env.reset(seed=seed)
        self.state = read_state(self.env, self.gym_env, obs)
        self._ret = 0.0

    def state_dict(self) -> dict[str, Any]:
        """Counters, returns and the current episode (its reset RNG state and actions)."""
        return {
            "steps": self.steps,
            "episodes": self.episodes,
            "returns": list(self.returns),
            "ret": self._ret,
            "reset_rng": self._reset_rng,
            "actions": list(self._actions),
            "state": torch.from_numpy(self.state.copy()),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Put the env back mid-episode: the same reset, then the episode's actions again."""
        if state["reset_rng"] is None:
            self._reset(self.seed)
        else:
            self.gym_env.unwrapped.np_random.bit_generator.state = state["reset_rng"]  # type: ignore[attr-defined]
            self._reset(None)
        for a in state["actions"]:
            obs, *_ = self.gym_env.step(int(a))
            self._actions.append(int(a))
            self.state = read_state(self.env, self.gym_env, obs)
        if not np.array_equal(self.state, state["state"].numpy()):
            raise RuntimeError("checkpoint: the env did not return to its saved state on replay")
        self.steps, self.episodes = int(state["steps"]), int(state["episodes"])
        self.returns, self._ret = list(state["returns"]), float(state["ret"])

    def step(self, epsilon: float | None = None) -> None:
        """One env step with the behaviour action; a new episode starts after an end."""
        action = self.policy(self.state, epsilon)
        obs, reward, terminated, truncated, _ = self.gym_env.step(action)
        self._actions.append(action)
        nxt = read_state(self.env, self.gym_env, obs)
        self.buffer.add(
            self.state, action, float(reward), nxt, terminated, truncated, self.episodes
        )
        self.steps += 1
        self._ret += float(reward)
        if terminated or truncated:
            self.returns.append(self._ret)
            self.episodes += 1
            self._reset(None)  # None: the env's reset RNG, seeded at the first reset, goes on
        else:
            self.state = nxt


def replay_loss(
    net: nn.Module,
    env: PaperEnv,
    batch: dict[str, np.ndarray],
    gamma: float,
    weights: MethodWeights,
    terminal: str,
    device: torch.device,
    dtype: torch.dtype,
) -> torch.Tensor:
    """Bellman loss of a batch; one forward pass over its B states then its B next states.

    terminal = "mask" drops the bootstrap where s' is terminated only; truncated rows (time
    limit) are always bootstrapped. "bootstrap" bootstraps everywhere (the paper).
    """
    if terminal not in ("bootstrap", "mask"):
        raise ValueError(f"unknown terminal handling {terminal!r} (bootstrap | mask)")
    n = len(batch["actions"])
    both = np.concatenate([batch["states"], batch["next_states"]], axis=0)
    q = net(torch.as_tensor(env.features(both), dtype=dtype, device=device))
    actions = torch.as_tensor(batch["actions"], dtype=torch.long, device=device)
    q_sa = q[:n].gather(1, actions[:, None])[:, 0]
    rewards = torch.as_tensor(batch["rewards"], dtype=dtype, device=device)
    mask = None
    if terminal == "mask":
        mask = torch.as_tensor(~batch["terminated"], dtype=dtype, device=device)
    return bellman_loss(q_sa, q[n:], rewards, gamma, weights, mask)


def buffer_loss(
    net: nn.Module,
    env: PaperEnv,
    buffer: ReplayBuffer,
    gamma: float,
    weights: MethodWeights,
    terminal: str,
    device: torch.device,
    dtype: torch.dtype,
) -> float:
    """The full Bellman loss over every transition in the buffer (no grad, in chunks)."""
    t = buffer.transitions()
    fields = t.arrays()
    total = 0.0
    with torch.no_grad():
        for lo in range(0, len(t), LOSS_CHUNK):
            chunk = {k: v[lo : lo + LOSS_CHUNK] for k, v in fields.items()}
            m = len(chunk["actions"])
            loss = replay_loss(net, env, chunk, gamma, weights, terminal, device, dtype)
            total += loss.item() * m
    return total / max(len(t), 1)


def make_buffer(env: PaperEnv, setting: SettingConfig, seed: int) -> ReplayBuffer:
    """The run's replay buffer; its sampling stream is the second child of the trial seed."""
    _, buf_seq = np.random.SeedSequence(seed).spawn(2)
    return ReplayBuffer(setting.buffer_size, env.state_dim, seed=buf_seq)


class OnlineLearner:
    """One member trained online: before each gradient step it acts in the env.

    `setting.warmup` random env steps first (at construction), then per gradient step
    `setting.env_steps_per_update` ε-greedy env steps and a uniform mini-batch of
    `setting.batch_size` from the replay. The final loss is over the whole buffer.
    Online settings are validated with the config (tdrg.config.validate).
    """

    k = 1
    fixed_data = False
    """The states measured are the replay's, which grows between evaluations."""

    def __init__(
        self,
        net: nn.Module,
        env: PaperEnv,
        weights: MethodWeights,
        gamma: float,
        terminal: str,
        train: TrainConfig,
        setting: SettingConfig,
        seed: int,
        device: torch.device,
    ) -> None:
        self.net, self.env, self.weights, self.gamma = net, env, weights, gamma
        self.terminal, self.setting, self.device = terminal, setting, device
        self.dtype = next(net.parameters()).dtype
        act_seq, _ = np.random.SeedSequence(seed).spawn(2)
        self.buffer = make_buffer(env, setting, seed)
        policy = EpsilonGreedy(
            net, env, setting.epsilon, np.random.default_rng(act_seq), device, self.dtype
        )
        self.gym_env = make_behaviour_env(env, setting.max_episode_steps)
        self.opt, self.sched = make_optimizer(net.parameters(), train, device)
        self.actor = _Actor(env, self.gym_env, self.buffer, policy, seed)
        self._seen = 0  # episodes already reported through `extras`
        for _ in range(setting.warmup):
            self.actor.step(epsilon=1.0)

    def losses(self, step: int) -> torch.Tensor:
        for _ in range(self.setting.env_steps_per_update):
            self.actor.step()
        batch = self.buffer.sample(self.setting.batch_size)
        loss = replay_loss(
            self.net,
            self.env,
            batch,
            self.gamma,
            self.weights,
            self.terminal,
            self.device,
            self.dtype,
        )
        return loss.reshape(1)

    def update(self, total: torch.Tensor) -> None:
        descend(total, self.opt, self.sched)

    def lr(self) -> float:
        return float(self.opt.param_groups[0]["lr"])

    def models(self) -> list[nn.Module]:
        return [self.net]

    def drop(self, k: int) -> None:
        pass

    def final_losses(self) -> list[float]:
        return [
            buffer_loss(
                self.net,
                self.env,
                self.buffer,
                self.gamma,
                self.weights,
                self.terminal,
                self.device,
                self.dtype,
            )
        ]

    def extras(self) -> dict[str, float]:
        """Behaviour statistics since the previous call: steps, episodes, returns, fill."""
        recent = self.actor.returns[self._seen :]
        self._seen = len(self.actor.returns)
        return {
            "env_steps": float(self.actor.steps),
            "episodes": float(self.actor.episodes),
            "episode_return": float(np.mean(recent)) if recent else math.nan,
            "buffer_fill": len(self.buffer) / self.buffer.capacity,
        }

    def state_dict(self) -> dict[str, Any]:
        """Network, Adam, schedule, replay, behaviour RNG and the env's episode so far."""
        return {
            "model": self.net.state_dict(),
            "opt": self.opt.state_dict(),
            "sched": self.sched.state_dict(),
            "buffer": self.buffer.state_dict(),
            "policy_rng": self.actor.policy.rng.bit_generator.state,
            "actor": self.actor.state_dict(),
            "seen": self._seen,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.net.load_state_dict(state["model"])
        self.opt.load_state_dict(state["opt"])
        self.sched.load_state_dict(state["sched"])
        self.buffer.load_state_dict(state["buffer"])
        self.actor.load_state_dict(state["actor"])
        self.actor.policy.rng.bit_generator.state = state["policy_rng"]
        self._seen = int(state["seen"])

    def eval_data(self) -> DistinctStates:
        """The distinct states of the replay now: what state values and sets are over online."""
        return distinct(self.buffer.transitions())

    def transitions(self) -> Transitions:
        """The replay's content now (at the end: what the run's data params describe)."""
        return self.buffer.transitions()

    def finish(self, live: list[int]) -> None:
        """Nothing to copy back: the network is trained in place."""

    def close(self) -> None:
        self.gym_env.close()
