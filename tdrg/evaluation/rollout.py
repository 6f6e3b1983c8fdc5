"""Greedy Q-values and rollouts: the accumulated reward of the greedy policy, batched.

Episodes run on `env.simulate` (the deterministic model, the paper's rewards) from fixed start
states (`env.eval_starts`), so an evaluation depends only on the network and the evaluation
seed. Success is the env's own rule (`env.success`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from tdrg.envs.base import PaperEnv


def _net_dtype_device(net: nn.Module) -> tuple[torch.dtype, torch.device]:
    """dtype and device of the first parameter (or buffer); float32 on the CPU for none."""
    for t in (*net.parameters(), *net.buffers()):
        return t.dtype, t.device
    return torch.float32, torch.device("cpu")


def q_values(
    net: nn.Module,
    env: PaperEnv,
    states: np.ndarray,
    device: torch.device | str | None = None,
) -> np.ndarray:
    """Q of (M, state_dim) states as an (M, n_actions) float64 array, without autograd.

    The features are cast to the net's dtype and put on `device` (default: the net's).
    """
    dtype, net_device = _net_dtype_device(net)
    x = torch.as_tensor(env.features(states), dtype=dtype, device=device or net_device)
    with torch.no_grad():
        q = net(x)
    return q.detach().to("cpu", torch.float64).numpy()


def greedy_actions(
    net: nn.Module, env: PaperEnv, states: np.ndarray, device: torch.device | str | None = None
) -> np.ndarray:
    """argmax_a Q(s, a) per state, (M,) int64; ties go to the lowest action index."""
    return np.argmax(q_values(net, env, states, device), axis=1).astype(np.int64)


@dataclass(frozen=True)
class Rollout:
    """Greedy episodes from given starts; per episode (E,) arrays."""

    returns: np.ndarray  # float64: undiscounted sum of the paper's rewards
    lengths: np.ndarray  # int64: steps taken (≤ horizon)
    terminated: np.ndarray  # bool: ended in a terminal state within the horizon
    success: np.ndarray  # bool: the env's rule (`env.success`)
    final_states: np.ndarray  # (E, state_dim) float64: the state each episode ended in

    @property
    def mean_return(self) -> float:
        return float(np.mean(self.returns))

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success))


def _tabular_policy(
    net: nn.Module, env: PaperEnv, device: torch.device | str | None
) -> np.ndarray | None:
    """Greedy action per cell of a tabular env (states are cell indices), else None."""
    n_states = getattr(env, "n_states", None)
    if n_states is None:
        return None
    cells = np.arange(n_states, dtype=np.float64).reshape(-1, 1)
    return greedy_actions(net, env, cells, device)


def rollout(
    net: nn.Module,
    env: PaperEnv,
    starts: np.ndarray,
    horizon: int,
    device: torch.device | str | None = None,
) -> Rollout:
    """Run the greedy policy of `net` from each start for at most `horizon` steps, batched.

    Every step is one forward pass over the still-running episodes and one `env.simulate`;
    an episode stops at its first terminal state. A tabular env (Grid World: `n_states`) needs
    one forward pass in all: the greedy action of every cell, then table look-ups.
    """
    return rollout_many([net], env, starts, horizon, device)[0]


def rollout_many(
    nets: list[nn.Module],
    env: PaperEnv,
    starts: np.ndarray,
    horizon: int,
    device: torch.device | str | None = None,
) -> list[Rollout]:
    """`rollout` of several nets from the same starts, sharing one `env.simulate` per step.

    Each net still acts on its own episodes with its own forward pass, so every result is the
    one `rollout(net, ...)` gives; the saving is the per-step loop and simulation overhead.
    """
    e = len(starts)
    k = len(nets)
    base = np.array(starts, dtype=np.float64).reshape(e, env.state_dim)
    states = np.tile(base, (k, 1))
    policies = [_tabular_policy(net, env, device) for net in nets]
    owner = np.repeat(np.arange(k), e)
    returns = np.zeros(k * e)
    lengths = np.zeros(k * e, dtype=np.int64)
    terminated = np.zeros(k * e, dtype=bool)
    running = np.ones(k * e, dtype=bool)
    actions = np.zeros(k * e, dtype=np.int64)
    for _ in range(horizon):
        idx = np.flatnonzero(running)
        if len(idx) == 0:
            break
        for j, net in enumerate(nets):
            mine = idx[owner[idx] == j]
            if len(mine) == 0:
                continue
            if policies[j] is None:
                actions[mine] = greedy_actions(net, env, states[mine], device)
            else:
                actions[mine] = policies[j][states[mine, 0].astype(np.int64)]
        nxt, rewards, term = env.simulate(states[idx], actions[idx])
        states[idx] = nxt
        returns[idx] += rewards
        lengths[idx] += 1
        terminated[idx] = term
        running[idx] = ~term
    success = env.success(states, terminated, lengths, horizon)
    return [
        Rollout(returns[sl], lengths[sl], terminated[sl], success[sl], states[sl])
        for sl in (slice(j * e, (j + 1) * e) for j in range(k))
    ]
