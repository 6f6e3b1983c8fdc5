"""Classic-control paper envs: simulate against gymnasium, rewards, features, make()."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from tdrg.envs.classic import Acrobot, CartPole, MountainCar, PaperReward, make_classic

NAMES = ["cartpole", "mountaincar", "acrobot"]


def random_states(name: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """States spread over (and a little past) each env's usual range, edge cases included."""
    if name == "cartpole":
        high = np.array([2.6, 3.0, 0.25, 3.5])
        return rng.uniform(-high, high, size=(n, 4))
    if name == "mountaincar":
        s = np.stack([rng.uniform(-1.2, 0.6, n), rng.uniform(-0.07, 0.07, n)], axis=1)
        s[: n // 10] = [-1.2, -0.01]  # left wall with leftward speed: velocity is zeroed
        s[n // 10 : n // 5, 0] = rng.uniform(0.45, 0.6, n // 5 - n // 10)  # near the goal
        return s
    high = np.array([math.pi, math.pi, 4 * math.pi, 9 * math.pi])
    return rng.uniform(-1.2 * high, 1.2 * high, size=(n, 4))  # beyond: wrap and bound act


def gym_step(env: gym.Env, state: np.ndarray, action: int) -> tuple[np.ndarray, bool]:
    """gymnasium's own step from `state` (its internal state set directly)."""
    u = env.unwrapped
    u.state = state.copy()
    if hasattr(u, "steps_beyond_terminated"):
        u.steps_beyond_terminated = None
    _, _, terminated, _, _ = u.step(action)
    return np.asarray(u.state, dtype=np.float64), bool(terminated)


def test_make_classic_names_and_unknown() -> None:
    assert isinstance(make_classic("cartpole", obs_scale=False), CartPole)
    assert isinstance(make_classic("mountaincar", obs_scale=True), MountainCar)
    assert isinstance(make_classic("acrobot", obs_scale=False), Acrobot)
    with pytest.raises(ValueError, match="acrobot.*cartpole.*mountaincar"):
        make_classic("pendulum", obs_scale=False)


@pytest.mark.parametrize(
    ("name", "gamma", "step", "terminal", "n_actions", "state_dim", "feature_dim"),
    [
        ("cartpole", 0.87, 1.0, -5.0, 2, 4, 4),
        ("mountaincar", 0.93, -1.0, 1.0, 3, 2, 2),
        ("acrobot", 0.98, -1.0, 0.0, 3, 4, 6),
    ],
)
def test_paper_constants(
    name: str,
    gamma: float,
    step: float,
    terminal: float,
    n_actions: int,
    state_dim: int,
    feature_dim: int,
) -> None:
    env = make_classic(name, obs_scale=False)
    assert env.name == name
    assert (env.default_gamma, env.step_reward, env.terminal_reward) == (gamma, step, terminal)
    assert (env.n_actions, env.state_dim, env.feature_dim) == (n_actions, state_dim, feature_dim)


@pytest.mark.parametrize("name", NAMES)
def test_simulate_matches_gymnasium_step(name: str) -> None:
    env = make_classic(name, obs_scale=False)
    genv = env.make_unwrapped()
    genv.reset(seed=0)
    states = random_states(name, 150, np.random.default_rng(1))
    for a in range(env.n_actions):
        actions = np.full(len(states), a)
        nxt, rewards, terminated = env.simulate(states, actions)
        assert nxt.shape == states.shape and nxt.dtype == np.float64
        assert terminated.dtype == bool and rewards.dtype == np.float64
        for i, s in enumerate(states):
            want, want_term = gym_step(genv, s, a)
            # Acrobot: gymnasium squares with libm pow, numpy with x*x: last-bit differences.
            np.testing.assert_allclose(nxt[i], want, rtol=0, atol=1e-12)
            assert terminated[i] == want_term
            assert rewards[i] == (env.terminal_reward if want_term else env.step_reward)
    assert terminated.any() or name == "acrobot"  # the sampled ranges reach termination


def test_simulate_exact_for_cartpole_and_mountaincar() -> None:
    """No transcendental subtleties there: bit-for-bit equal to gymnasium."""
    for name in ["cartpole", "mountaincar"]:
        env = make_classic(name, obs_scale=False)
        genv = env.make_unwrapped()
        genv.reset(seed=0)
        states = random_states(name, 100, np.random.default_rng(2))
        actions = np.arange(len(states)) % env.n_actions
        nxt, _, _ = env.simulate(states, actions)
        want = np.array(
            [gym_step(genv, s, int(a))[0] for s, a in zip(states, actions, strict=True)]
        )
        assert np.array_equal(nxt, want)


def test_mountaincar_left_wall_zeroes_velocity() -> None:
    nxt, _, term = MountainCar().simulate(np.array([[-1.2, -0.01]]), np.array([0]))
    assert nxt[0, 0] == -1.2 and nxt[0, 1] == 0.0 and not term[0]


@pytest.mark.parametrize(
    ("env", "state", "action", "reward"),
    [
        (CartPole(), [2.39, 1.0, 0.0, 0.0], 1, -5.0),  # x passes 2.4
        (CartPole(), [0.0, 0.0, 0.2, 1.0], 1, -5.0),  # θ passes 12°
        (MountainCar(), [0.49, 0.07], 2, 1.0),  # reaches the flag moving right
        (Acrobot(), [math.pi, 0.0, 0.0, 0.0], 1, 0.0),  # upright: height 2 > 1
    ],
)
def test_terminal_reward_on_terminating_state(
    env: CartPole | MountainCar | Acrobot, state: list[float], action: int, reward: float
) -> None:
    _, r, term = env.simulate(np.array([state]), np.array([action]))
    assert term[0] and r[0] == reward
    genv = env.make_unwrapped()
    genv.reset(seed=0)
    assert gym_step(genv, np.array(state), action)[1]


@pytest.mark.parametrize("name", NAMES)
def test_step_reward_on_resting_state(name: str) -> None:
    env = make_classic(name, obs_scale=False)
    state = {"cartpole": [0.0] * 4, "mountaincar": [-0.5, 0.0], "acrobot": [0.0] * 4}[name]
    _, r, term = env.simulate(np.array([state]), np.array([0]))
    assert not term[0] and r[0] == env.step_reward


@pytest.mark.parametrize("name", NAMES)
def test_features_equal_gymnasium_observation(name: str) -> None:
    env = make_classic(name, obs_scale=False)
    genv = env.make_unwrapped()
    genv.reset(seed=3)
    rng = np.random.default_rng(3)
    obs_list, states = [], []
    for _ in range(30):
        obs, _, terminated, _, _ = genv.step(int(rng.integers(env.n_actions)))
        obs_list.append(obs)
        states.append(env.get_state(genv))
        if terminated:
            genv.reset()
    f = env.features(np.array(states))
    assert f.dtype == np.float32 and f.shape == (30, env.feature_dim)
    np.testing.assert_allclose(f, np.array(obs_list), rtol=0, atol=1e-7)


@pytest.mark.parametrize("name", NAMES)
def test_scaled_features_lie_in_about_unit_range(name: str) -> None:
    env = make_classic(name, obs_scale=True)
    # states that running episodes visit (non-terminal Cart Pole stays within ±12°, ±2.4)
    high = {
        "cartpole": [2.4, 3.0, 0.2095, 3.5],
        "mountaincar": [0.6, 0.07],
        "acrobot": [math.pi, math.pi, 4 * math.pi, 9 * math.pi],
    }[name]
    states = np.random.default_rng(4).uniform(-np.array(high), high, size=(500, len(high)))
    if name == "mountaincar":
        states[:, 0] = np.random.default_rng(5).uniform(-1.2, 0.6, 500)
    f = env.features(states)
    assert f.dtype == np.float32 and f.shape == (500, env.feature_dim)
    assert np.abs(f).max() <= 1.0 + 1e-6
    assert np.abs(f).max() > 0.9  # the scale is not far too large either
    unscaled = make_classic(name, obs_scale=False).features(states)
    assert not np.array_equal(f, unscaled)


def test_features_accept_a_single_state() -> None:
    assert Acrobot().features(np.zeros(4)).shape == (1, 6)


def test_make_pays_paper_rewards_and_terminates() -> None:
    env = CartPole().make()
    assert isinstance(env, PaperReward) and isinstance(env, gym.Wrapper)
    env.reset(seed=0)
    env.action_space.seed(0)
    rewards = []
    for _ in range(500):
        _, r, terminated, truncated, _ = env.step(1)  # always push right: falls soon
        rewards.append(r)
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert rewards[-1] == -5.0 and all(r == 1.0 for r in rewards[:-1])


def test_make_reports_time_limit_as_truncated() -> None:
    env = MountainCar().make()  # 200-step limit; doing nothing never reaches the flag
    env.reset(seed=0)
    steps = 0
    while True:
        _, r, terminated, truncated, _ = env.step(1)
        steps += 1
        assert r == -1.0
        if terminated or truncated:
            break
    assert steps == 200 and truncated and not terminated


def test_make_acrobot_step_reward() -> None:
    env = Acrobot().make()
    env.reset(seed=0)
    _, r, terminated, truncated, _ = env.step(1)
    assert (r, terminated, truncated) == (-1.0, False, False)
