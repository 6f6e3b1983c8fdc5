"""Cart Pole, Mountain Car and Acrobot with the paper's rewards, batched over states.

`simulate` re-implements gymnasium 1.4's classic-control dynamics (the same equations as gym
0.21's) in vectorised numpy, keeping gymnasium's order of floating-point operations so that it
matches a single-env `step` from the same state to the last bit or nearly (Acrobot: numpy
arrays square with `x*x` where gymnasium's scalars call libm `pow`, off by an ulp at times).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

FloatFn = Callable[[Any], Any]
State4 = tuple[Any, Any, Any, Any]  # Acrobot (θ1, θ2, dθ1, dθ2), floats or arrays


class PaperReward(gym.Wrapper):
    """Pays the paper's reward: `terminal` on a terminating step, else `step`.

    Truncation (the time limit) passes through unchanged and is never treated as terminal.
    """

    def __init__(self, env: gym.Env, step: float, terminal: float) -> None:
        super().__init__(env)
        self.step_reward = step
        self.terminal_reward = terminal

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, _, terminated, truncated, info = self.env.step(action)
        reward = self.terminal_reward if terminated else self.step_reward
        return obs, reward, bool(terminated), bool(truncated), info


class _Classic:
    """Shared parts: paper rewards, feature scaling, the gymnasium env."""

    name: str
    gym_id: str
    n_actions: int
    state_dim: int
    feature_dim: int
    default_gamma: float
    step_reward: float
    terminal_reward: float
    # features are (obs - offset) / scale when obs_scale is on
    feature_offset: np.ndarray
    feature_scale: np.ndarray
    horizon: int
    objective: str = "goal"
    exact_math: bool = False
    """Whether `data.exact_math` (correctly rounded sin/cos) changes this env's dataset."""

    def __init__(self, obs_scale: bool = False) -> None:
        self.obs_scale = obs_scale

    def eval_starts(self, n_episodes: int, seed: int) -> np.ndarray:
        """The states gymnasium's own `reset(seed=seed + i)` draws, i = 0..n_episodes-1."""
        gym_env = self.make()
        try:
            rows = []
            for i in range(n_episodes):
                gym_env.reset(seed=seed + i)
                rows.append(self.get_state(gym_env))
        finally:
            gym_env.close()
        return np.asarray(rows, dtype=np.float64).reshape(n_episodes, self.state_dim)

    def success(
        self, final_states: np.ndarray, terminated: np.ndarray, lengths: np.ndarray, horizon: int
    ) -> np.ndarray:
        """Goal envs: terminated within the horizon (their only terminal states are goals)."""
        return np.asarray(terminated, dtype=bool).copy()

    def observations(self, states: np.ndarray) -> np.ndarray:
        """Gymnasium's observation of each state, in float64 (before the float32 cast)."""
        return np.asarray(states, dtype=np.float64)

    def features(self, states: np.ndarray) -> np.ndarray:
        """Network input for (M, state_dim) states: (M, feature_dim) float32."""
        obs = self.observations(np.atleast_2d(np.asarray(states, dtype=np.float64)))
        if self.obs_scale:
            obs = (obs - self.feature_offset) / self.feature_scale
        return obs.astype(np.float32)

    def rewards(self, terminated: np.ndarray) -> np.ndarray:
        """The paper's reward of each transition from whether it terminates."""
        return np.where(terminated, self.terminal_reward, self.step_reward).astype(np.float64)

    def make(self) -> gym.Env:
        """Gymnasium's env (with its usual time limit) paying the paper's rewards."""
        return PaperReward(gym.make(self.gym_id), self.step_reward, self.terminal_reward)

    def make_unwrapped(self) -> gym.Env:
        """Gymnasium's bare env: no time limit, no checker, gymnasium's own rewards."""
        return gym.make(self.gym_id).unwrapped

    def get_state(self, env: gym.Env) -> np.ndarray:
        """The internal state of an (unwrapped) gymnasium env as a float64 row."""
        return np.asarray(env.unwrapped.state, dtype=np.float64).copy()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(obs_scale={self.obs_scale})"


class CartPole(_Classic):
    """Cart Pole, state (x, ẋ, θ, θ̇); paper: γ 0.87, step +1, terminal −5.

    Observation scaling: x/2.4, ẋ/3, θ/0.21, θ̇/3.5.
    """

    name = "cartpole"
    gym_id = "CartPole-v1"
    horizon = 500  # CartPole-v1's time limit; a good policy never terminates
    objective = "survival"
    n_actions = 2
    state_dim = 4
    feature_dim = 4
    default_gamma = 0.87
    step_reward = 1.0
    terminal_reward = -5.0
    feature_offset = np.zeros(4)
    feature_scale = np.array([2.4, 3.0, 0.21, 3.5])

    gravity = 9.8
    masscart = 1.0
    masspole = 0.1
    total_mass = masspole + masscart
    length = 0.5
    polemass_length = masspole * length
    force_mag = 10.0
    tau = 0.02
    theta_threshold_radians = 12 * 2 * math.pi / 360
    x_threshold = 2.4

    def success(
        self, final_states: np.ndarray, terminated: np.ndarray, lengths: np.ndarray, horizon: int
    ) -> np.ndarray:
        """Survived: never terminated and ran all `horizon` steps."""
        return ~np.asarray(terminated, dtype=bool) & (lengths >= horizon)

    def simulate(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One Euler step per row, as gymnasium's CartPoleEnv.step."""
        s = np.atleast_2d(np.asarray(states, dtype=np.float64))
        a = np.asarray(actions).reshape(-1)
        x, x_dot, theta, theta_dot = s.T
        force = np.where(a == 1, self.force_mag, -self.force_mag)
        costheta = np.cos(theta)
        sintheta = np.sin(theta)
        temp = (force + self.polemass_length * np.square(theta_dot) * sintheta) / self.total_mass
        thetaacc = (self.gravity * sintheta - costheta * temp) / (
            self.length * (4.0 / 3.0 - self.masspole * np.square(costheta) / self.total_mass)
        )
        xacc = temp - self.polemass_length * thetaacc * costheta / self.total_mass
        x = x + self.tau * x_dot
        x_dot = x_dot + self.tau * xacc
        theta = theta + self.tau * theta_dot
        theta_dot = theta_dot + self.tau * thetaacc
        terminated = (
            (x < -self.x_threshold)
            | (x > self.x_threshold)
            | (theta < -self.theta_threshold_radians)
            | (theta > self.theta_threshold_radians)
        )
        nxt = np.stack([x, x_dot, theta, theta_dot], axis=1)
        return nxt, self.rewards(terminated), terminated


class MountainCar(_Classic):
    """Mountain Car, state (position, velocity); paper: γ 0.93, step −1, terminal +1.

    Observation scaling: position (p + 0.3)/0.9, velocity v/0.07.
    """

    name = "mountaincar"
    horizon = 1000  # gymnasium's 200 leaves almost every policy at -200
    gym_id = "MountainCar-v0"
    n_actions = 3
    state_dim = 2
    feature_dim = 2
    default_gamma = 0.93
    step_reward = -1.0
    terminal_reward = 1.0
    feature_offset = np.array([-0.3, 0.0])
    feature_scale = np.array([0.9, 0.07])

    min_position = -1.2
    max_position = 0.6
    max_speed = 0.07
    goal_position = 0.5
    goal_velocity = 0.0
    force = 0.001
    gravity = 0.0025

    def simulate(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step per row, as gymnasium's MountainCarEnv.step."""
        s = np.atleast_2d(np.asarray(states, dtype=np.float64))
        a = np.asarray(actions).reshape(-1).astype(np.int64)
        position, velocity = s.T
        velocity = velocity + ((a - 1) * self.force + np.cos(3 * position) * (-self.gravity))
        velocity = np.clip(velocity, -self.max_speed, self.max_speed)
        position = position + velocity
        position = np.clip(position, self.min_position, self.max_position)
        velocity = np.where((position == self.min_position) & (velocity < 0), 0.0, velocity)
        terminated = (position >= self.goal_position) & (velocity >= self.goal_velocity)
        nxt = np.stack([position, velocity], axis=1)
        return nxt, self.rewards(terminated), terminated


def _acrobot_dsdt(s: State4, a: Any, sin: FloatFn, cos: FloatFn, sq: FloatFn) -> State4:
    """Acrobot's 'book' derivatives, gymnasium's expressions verbatim (scalars or arrays)."""
    m1 = m2 = l1 = I1 = I2 = 1.0
    lc1 = lc2 = 0.5
    g = 9.8
    pi = math.pi
    theta1, theta2, dtheta1, dtheta2 = s
    cos_t2 = cos(theta2)
    sin_t2 = sin(theta2)
    d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * cos_t2) + I1 + I2
    d2 = m2 * (lc2**2 + l1 * lc2 * cos_t2) + I2
    phi2 = m2 * lc2 * g * cos(theta1 + theta2 - pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * sq(dtheta2) * sin_t2
        - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * sin_t2
        + (m1 * lc1 + m2 * l1) * g * cos(theta1 - pi / 2)
        + phi2
    )
    ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * sq(dtheta1) * sin_t2 - phi2) / (
        m2 * lc2**2 + I2 - sq(d2) / d1
    )
    ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
    return dtheta1, dtheta2, ddtheta1, ddtheta2


def acrobot_step(
    s: State4, torque: Any, sin: FloatFn, cos: FloatFn, sq: FloatFn
) -> tuple[State4, Any]:
    """One RK4 step of `Acrobot.dt`, wrap and bound, and the terminal test (scalars or arrays).

    The math functions are parameters so the same expressions run vectorised (numpy) or on
    Python floats with correctly rounded sin, cos and squares (exact, gym-0.21-era libm).
    """
    dt = Acrobot.dt
    dt2 = dt / 2.0

    def shift(k: State4, h: float) -> State4:
        return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3])

    k1 = _acrobot_dsdt(s, torque, sin, cos, sq)
    k2 = _acrobot_dsdt(shift(k1, dt2), torque, sin, cos, sq)
    k3 = _acrobot_dsdt(shift(k2, dt2), torque, sin, cos, sq)
    k4 = _acrobot_dsdt(shift(k3, dt), torque, sin, cos, sq)
    h = dt / 6.0
    ns = [y + h * (a + 2 * b + 2 * c + d) for y, a, b, c, d in zip(s, k1, k2, k3, k4, strict=True)]
    pi = math.pi
    ns[0] = _wrap(ns[0], -pi, pi)
    ns[1] = _wrap(ns[1], -pi, pi)
    ns[2] = _bound(ns[2], -Acrobot.MAX_VEL_1, Acrobot.MAX_VEL_1)
    ns[3] = _bound(ns[3], -Acrobot.MAX_VEL_2, Acrobot.MAX_VEL_2)
    terminated = -cos(ns[0]) - cos(ns[1] + ns[0]) > 1.0
    return (ns[0], ns[1], ns[2], ns[3]), terminated


def _wrap(x: Any, m: float, big_m: float) -> Any:
    """gymnasium's `wrap`, element-wise for arrays."""
    diff = big_m - m
    if isinstance(x, np.ndarray):
        x = x.copy()
        while (hi := x > big_m).any():
            x[hi] = x[hi] - diff
        while (lo := x < m).any():
            x[lo] = x[lo] + diff
        return x
    while x > big_m:
        x = x - diff
    while x < m:
        x = x + diff
    return x


def _bound(x: Any, m: float, big_m: float) -> Any:
    """gymnasium's `bound`: min(max(x, m), M), element-wise for arrays."""
    if isinstance(x, np.ndarray):
        return np.minimum(np.maximum(x, m), big_m)
    return min(max(x, m), big_m)


class Acrobot(_Classic):
    """Acrobot, state (θ1, θ2, dθ1, dθ2); paper: γ 0.98, step −1, terminal 0.

    Features are gymnasium's observation (cos θ1, sin θ1, cos θ2, sin θ2, dθ1, dθ2); scaling
    divides the velocities by their bounds 4π and 9π (the rest already lies in [−1, 1]).
    """

    name = "acrobot"
    horizon = 500  # Acrobot-v1's time limit
    exact_math = True
    gym_id = "Acrobot-v1"
    n_actions = 3
    state_dim = 4
    feature_dim = 6
    default_gamma = 0.98
    step_reward = -1.0
    terminal_reward = 0.0
    feature_offset = np.zeros(6)
    feature_scale = np.array([1.0, 1.0, 1.0, 1.0, 4 * math.pi, 9 * math.pi])

    dt = 0.2
    MAX_VEL_1 = 4 * math.pi
    MAX_VEL_2 = 9 * math.pi
    AVAIL_TORQUE = (-1.0, 0.0, 1.0)

    def observations(self, states: np.ndarray) -> np.ndarray:
        """(cos θ1, sin θ1, cos θ2, sin θ2, dθ1, dθ2) as gymnasium's `_get_ob`."""
        t1, t2, d1, d2 = np.asarray(states, dtype=np.float64).T
        return np.stack([np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2), d1, d2], axis=1)

    def simulate(
        self, states: np.ndarray, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One RK4 step per row, as gymnasium's AcrobotEnv.step (no torque noise)."""
        s = np.atleast_2d(np.asarray(states, dtype=np.float64))
        a = np.asarray(actions).reshape(-1).astype(np.int64)
        torque = np.asarray(self.AVAIL_TORQUE)[a]
        ns, terminated = acrobot_step(tuple(s.T), torque, np.sin, np.cos, np.square)
        return np.stack(ns, axis=1), self.rewards(terminated), np.asarray(terminated)


ENVS: dict[str, type[_Classic]] = {
    "cartpole": CartPole,
    "mountaincar": MountainCar,
    "acrobot": Acrobot,
}


def make_classic(name: str, obs_scale: bool = False) -> CartPole | MountainCar | Acrobot:
    """The classic-control paper env called `name` (cartpole, mountaincar, acrobot)."""
    try:
        cls = ENVS[name]
    except KeyError:
        raise ValueError(f"unknown classic env {name!r}; choose from {sorted(ENVS)}") from None
    return cls(obs_scale=obs_scale)  # type: ignore[return-value]
