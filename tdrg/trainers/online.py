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
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from tdrg.config import SettingConfig, TrainConfig
from tdrg.data.replay import ReplayBuffer
from tdrg.envs.base import PaperEnv
from tdrg.gradients import MethodWeights, bellman_loss
from tdrg.trainers.offline import (
    DivergedError,
    DivergenceGuard,
    EvalFn,
    LogFn,
    descend,
    make_optimizer,
)

EnvFn = Callable[[int, dict[str, float]], None]  # (step, stats)
LOSS_CHUNK = 8192
"""Rows per forward pass of the full-buffer loss (bounds its memory)."""


@dataclass
class OnlineResult:
    """What an online run leaves: final full-buffer loss, behaviour statistics, the buffer."""

    final_loss: float
    env_steps: int
    episodes: int
    episode_returns: list[float]
    buffer: ReplayBuffer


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
        self._reset(seed)

    def _reset(self, seed: int | None) -> None:
        obs, _ = self.gym_env.reset(seed=seed)
        self.state = read_state(self.env, self.gym_env, obs)
        self._ret = 0.0

    def step(self, epsilon: float | None = None) -> None:
        """One env step with the behaviour action; a new episode starts after an end."""
        action = self.policy(self.state, epsilon)
        obs, reward, terminated, truncated, _ = self.gym_env.step(action)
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


def train_online(
    net: nn.Module,
    env: PaperEnv,
    weights: MethodWeights,
    gamma: float,
    terminal: str,
    train: TrainConfig,
    setting: SettingConfig,
    seed: int,
    device: torch.device,
    on_log: LogFn | None = None,
    on_eval: EvalFn | None = None,
    eval_every: int = 0,
    on_env: EnvFn | None = None,
    desc: str = "train",
    buffer: ReplayBuffer | None = None,
) -> OnlineResult:
    """`setting.warmup` random env steps, then `train.steps` x (env steps, one Adam step).

    Each gradient step follows `setting.env_steps_per_update` ε-greedy env steps and fits a
    uniform mini-batch of `setting.batch_size`. `on_log(step, loss, lr)` gets the mini-batch
    loss every `train.log_every` steps (before that step's update) and, at `train.steps`, the
    full-buffer loss; `on_env(step, stats)` comes at the same steps; `on_eval(step, net)`
    every `eval_every` steps (if > 0) and after the last. Pass `buffer` (from `make_buffer`)
    to watch the replay content from the callbacks.
    """
    if setting.warmup < 0 or setting.env_steps_per_update < 0:
        raise ValueError("setting.warmup and setting.env_steps_per_update must be >= 0")
    if setting.warmup + setting.env_steps_per_update == 0:
        raise ValueError("no env steps before the first gradient step: the buffer is empty")
    if setting.batch_size <= 0:
        raise ValueError(f"setting.batch_size must be positive, got {setting.batch_size}")
    dtype = next(net.parameters()).dtype
    act_seq, _ = np.random.SeedSequence(seed).spawn(2)
    if buffer is None:
        buffer = make_buffer(env, setting, seed)
    guard = DivergenceGuard(train.max_loss_ratio)
    policy = EpsilonGreedy(net, env, setting.epsilon, np.random.default_rng(act_seq), device, dtype)
    gym_env = make_behaviour_env(env, setting.max_episode_steps)
    opt, sched = make_optimizer(net, train, device)
    bar = tqdm(
        total=train.steps, desc=desc, unit="step", disable=not train.progress, mininterval=1.0
    )
    seen = 0  # episodes already reported through on_env

    def env_stats() -> dict[str, float]:
        nonlocal seen
        recent = actor.returns[seen:]
        seen = len(actor.returns)
        return {
            "env_steps": float(actor.steps),
            "episodes": float(actor.episodes),
            "episode_return": float(np.mean(recent)) if recent else math.nan,
            "buffer_fill": len(buffer) / buffer.capacity,
        }

    try:
        actor = _Actor(env, gym_env, buffer, policy, seed)
        for _ in range(setting.warmup):
            actor.step(epsilon=1.0)
        for step in range(train.steps):
            for _ in range(setting.env_steps_per_update):
                actor.step()
            batch = buffer.sample(setting.batch_size)
            loss = replay_loss(net, env, batch, gamma, weights, terminal, device, dtype)
            value = loss.item()  # cheap: acting already syncs every step
            guard.check(value, step)
            if step % train.log_every == 0:
                lr = opt.param_groups[0]["lr"]
                if on_log is not None:
                    on_log(step, value, lr)
                if on_env is not None:
                    on_env(step, env_stats())
                bar.set_postfix(
                    loss=f"{value:.3g}", lr=f"{lr:.2g}", episodes=actor.episodes, refresh=False
                )
            if on_eval is not None and eval_every > 0 and step % eval_every == 0:
                on_eval(step, net)
            descend(loss, opt, sched)
            bar.update(1)
    finally:
        bar.close()
        gym_env.close()
    final = buffer_loss(net, env, buffer, gamma, weights, terminal, device, dtype)
    if not math.isfinite(final):
        raise DivergedError(f"loss is {final} after the last step ({train.steps})")
    if on_log is not None:
        on_log(train.steps, final, opt.param_groups[0]["lr"])
    if on_env is not None:
        on_env(train.steps, env_stats())
    if on_eval is not None:
        on_eval(train.steps, net)
    return OnlineResult(
        final_loss=final,
        env_steps=actor.steps,
        episodes=actor.episodes,
        episode_returns=list(actor.returns),
        buffer=buffer,
    )
