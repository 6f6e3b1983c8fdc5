"""What every paper environment offers the rest of tdrg (data, training, evaluation)."""

from __future__ import annotations

from typing import Protocol

import gymnasium as gym
import numpy as np


class PaperEnv(Protocol):
    """A deterministic environment with the paper's rewards, batched over states.

    A *state* is the environment's full internal state as a float64 row (Grid World: the cell
    index; Cart Pole / Mountain Car: gymnasium's `state`; Acrobot: the four angles/velocities).
    Everything that simulates, stores or deduplicates works on states; the network sees
    `features(states)`.
    """

    name: str
    n_actions: int
    state_dim: int
    feature_dim: int
    default_gamma: float
    step_reward: float

    def features(self, states: np.ndarray) -> np.ndarray:
        """Network input for (M, state_dim) states: (M, feature_dim) float32."""
        ...

    def simulate(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One deterministic step for each row: (next_states, paper rewards, terminated)."""
        ...

    def make(self) -> gym.Env:
        """A gymnasium env that pays the paper's rewards (for rollouts and online training)."""
        ...
