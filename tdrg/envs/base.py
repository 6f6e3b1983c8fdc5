"""What every paper environment offers the rest of tdrg: its dynamics, rewards and facts.

An env carries the facts that differ between environments (evaluation horizon, objective,
success rule, evaluation starts), so the trainers and the evaluator never branch on an env's
name. What builds its dataset and its extra measurements (higher layers) is wired at
registration: `register_env` in tdrg/run/registry.py. Adding an env is one module, one
`register_env` call and its presets.
"""

from __future__ import annotations

from typing import Literal, Protocol

import gymnasium as gym
import numpy as np

Objective = Literal["goal", "survival"]
"""goal: episodes end well at a goal (Grid World, Mountain Car, Acrobot); survival: a good
policy never terminates (Cart Pole). The regime rule and success rule depend on it."""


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
    horizon: int
    """Steps per evaluation episode; an episode still running then is cut there."""
    objective: Objective

    def features(self, states: np.ndarray) -> np.ndarray:
        """Network input for (M, state_dim) states: (M, feature_dim) float32."""
        ...

    def simulate(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One deterministic step for each row: (next_states, paper rewards, terminated)."""
        ...

    def make(self) -> gym.Env:
        """A gymnasium env that pays the paper's rewards (online training)."""
        ...

    def eval_starts(self, n_episodes: int, seed: int) -> np.ndarray:
        """Fixed evaluation start states, (n_episodes, state_dim) float64."""
        ...

    def success(
        self, final_states: np.ndarray, terminated: np.ndarray, lengths: np.ndarray, horizon: int
    ) -> np.ndarray:
        """Per-episode success (bool) of greedy episodes that ended as given."""
        ...
