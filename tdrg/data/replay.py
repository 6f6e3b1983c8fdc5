"""A ring replay buffer of (s, a, r, s', terminated, truncated) for online training.

States are the `PaperEnv` float64 rows (not features), like `Transitions`, so the buffer's
content can be analysed with the same tools as an offline dataset.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tdrg.data.transitions import Transitions

SeedLike = int | np.random.SeedSequence


class ReplayBuffer:
    """Fixed-capacity FIFO of transitions; `sample` draws uniformly with replacement.

    When full, each `add` overwrites the oldest transition. Sampling uses a private
    `np.random.Generator` seeded from `seed`, so a run's mini-batches depend on nothing global.
    """

    def __init__(self, capacity: int, state_dim: int, seed: SeedLike = 0) -> None:
        if capacity <= 0:
            raise ValueError(f"capacity must be positive, got {capacity}")
        if state_dim <= 0:
            raise ValueError(f"state_dim must be positive, got {state_dim}")
        self.capacity = int(capacity)
        self.state_dim = int(state_dim)
        self._rng = np.random.default_rng(seed)
        self._states = np.zeros((capacity, state_dim), dtype=np.float64)
        self._actions = np.zeros(capacity, dtype=np.int64)
        self._rewards = np.zeros(capacity, dtype=np.float64)
        self._next_states = np.zeros((capacity, state_dim), dtype=np.float64)
        self._terminated = np.zeros(capacity, dtype=bool)
        self._truncated = np.zeros(capacity, dtype=bool)
        self._episodes = np.zeros(capacity, dtype=np.int64)
        self._next = 0  # slot the next `add` writes
        self._size = 0

    def __len__(self) -> int:
        return self._size

    @property
    def full(self) -> bool:
        return self._size == self.capacity

    def add(
        self,
        state: np.ndarray,
        action: int,
        reward: float,
        next_state: np.ndarray,
        terminated: bool,
        truncated: bool,
        episode: int = 0,
    ) -> None:
        """Store one transition; a step both terminal and at the time limit is stored terminal.

        `truncated` marks a time-limit cut with a non-terminal s' (bootstrapped even when
        masking); it is cleared when `terminated` is set, since s' is then truly terminal.
        """
        i = self._next
        self._states[i] = np.asarray(state, dtype=np.float64).reshape(self.state_dim)
        self._actions[i] = int(action)
        self._rewards[i] = float(reward)
        self._next_states[i] = np.asarray(next_state, dtype=np.float64).reshape(self.state_dim)
        self._terminated[i] = bool(terminated)
        self._truncated[i] = bool(truncated) and not bool(terminated)
        self._episodes[i] = int(episode)
        self._next = (i + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    def _fields(self, idx: np.ndarray) -> dict[str, np.ndarray]:
        return {
            "states": self._states[idx],
            "actions": self._actions[idx],
            "rewards": self._rewards[idx],
            "next_states": self._next_states[idx],
            "terminated": self._terminated[idx],
            "truncated": self._truncated[idx],
            "episodes": self._episodes[idx],
        }

    def sample(self, batch_size: int) -> dict[str, np.ndarray]:
        """`batch_size` transitions drawn uniformly with replacement (fresh arrays, by field)."""
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = self._rng.integers(0, self._size, size=int(batch_size))
        return self._fields(idx)

    def order(self) -> np.ndarray:
        """Slot indices of the current content, oldest first."""
        if not self.full:
            return np.arange(self._size)
        return (np.arange(self.capacity) + self._next) % self.capacity

    def transitions(self) -> Transitions:
        """The current content as `Transitions`, oldest first (`episodes`: episode counter)."""
        return Transitions(**self._fields(self.order()))

    _ARRAYS = (
        "_states",
        "_actions",
        "_rewards",
        "_next_states",
        "_terminated",
        "_truncated",
        "_episodes",
    )

    def state_dict(self) -> dict[str, Any]:
        """The content (as tensors), the write position and the sampling RNG's state."""
        import torch

        arrays = {k: torch.from_numpy(getattr(self, k)[: self._size].copy()) for k in self._ARRAYS}
        return {
            "arrays": arrays,
            "next": self._next,
            "size": self._size,
            "rng": self._rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        size = int(state["size"])
        if size > self.capacity:
            raise ValueError(f"checkpoint buffer of {size} rows exceeds capacity {self.capacity}")
        for k in self._ARRAYS:
            getattr(self, k)[:size] = state["arrays"][k].numpy()
        self._next, self._size = int(state["next"]), size
        self._rng.bit_generator.state = state["rng"]
