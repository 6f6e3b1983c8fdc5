"""The paper's random-play datasets for Cart Pole, Mountain Car and Acrobot.

Seeding follows gym 0.21 (see the protocol): resets draw from `legacy_np_random(seed)`, set once
as the env's generator; actions are `RandomState(seed).randint(n_actions)` at every step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from mpmath.libmp import (
    from_float,
    from_man_exp,
    fzero,
    mpf_add,
    mpf_cos,
    mpf_sin,
    mpf_sub,
    to_float,
)
from tqdm import tqdm

from tdrg.data.legacy_seeding import legacy_np_random
from tdrg.data.transitions import Transitions
from tdrg.envs.classic import Acrobot, acrobot_step, make_classic

MAX_EPISODE_STEPS = 1_000_000
MpfTuple = tuple[Any, ...]  # mpmath's raw (sign, mantissa, exponent, bitcount)


def _correctly_rounded(fn: Callable[[MpfTuple, int, str], MpfTuple], x: float) -> float:
    """fn(x) rounded once to the nearest float64, Ziv-style: widen until the rounding is sure.

    mpmath's own 53-bit result is not always correctly rounded (119 of the ~248k sin/cos calls
    of Acrobot seed 190 differ, giving 18059 transitions instead of 13771), so evaluate at a
    higher precision and round that; the ±16-ulp bracket covers mpmath's working error.
    """
    mx = from_float(x)
    wp = 128
    while True:
        y = fn(mx, wp, "n")
        if y == fzero:
            return x  # sin(±0) = ±0; cos is never 0 at a float
        _, _, exp, bc = y
        err = from_man_exp(16, exp + bc - wp)
        lo = to_float(mpf_sub(y, err), rnd="n")
        if lo == to_float(mpf_add(y, err), rnd="n"):
            return lo
        wp *= 2


def exact_sin(x: float) -> float:
    """sin(x) correctly rounded to float64 (glibc <= 2.27 gave this; today's libm may not)."""
    return _correctly_rounded(mpf_sin, x)


def exact_cos(x: float) -> float:
    """cos(x) correctly rounded to float64 (glibc <= 2.27 gave this; today's libm may not)."""
    return _correctly_rounded(mpf_cos, x)


def exact_square(x: float) -> float:
    """x² correctly rounded (`x*x`; today's libm `pow(x, 2)` is off by an ulp at times)."""
    return x * x


def _exact_acrobot_step(state: np.ndarray, action: int) -> tuple[np.ndarray, bool]:
    """Acrobot's step on Python floats with correctly rounded sin, cos and squares."""
    s = (float(state[0]), float(state[1]), float(state[2]), float(state[3]))
    ns, terminated = acrobot_step(
        s, Acrobot.AVAIL_TORQUE[action], exact_sin, exact_cos, exact_square
    )
    return np.array(ns, dtype=np.float64), bool(terminated)


def random_play(
    name: str,
    seed: int,
    episodes: int,
    exact_math: bool = False,
    progress: bool = False,
    *,
    max_episode_steps: int = MAX_EPISODE_STEPS,
) -> Transitions:
    """`episodes` random-play episodes of a classic env, each run to termination, all kept.

    Cart Pole seed 100 × 100 → 2184, Mountain Car seed 550 × 3 → 14826, Acrobot seed 190 × 10 →
    13838 with today's libm and 13771 (the paper's) with `exact_math=True`, which steps Acrobot
    with correctly rounded sin, cos and squares; Cart Pole and Mountain Car ignore `exact_math`
    (their sizes do not depend on it). An episode longer than `max_episode_steps` raises
    RuntimeError, so a bad seed cannot hang.

    One function on purpose: the paper's numbers depend on the exact order of the legacy RNG
    calls (the reset's draws, one action draw, one step), and here it reads top to bottom.
    """
    spec = make_classic(name, obs_scale=False)
    env = spec.make_unwrapped()
    env._np_random = legacy_np_random(seed)  # once: resets are never reseeded
    action_rng = np.random.RandomState(seed)
    exact = exact_math and name == "acrobot"

    states: list[np.ndarray] = []
    next_states: list[np.ndarray] = []
    actions: list[int] = []
    terminated: list[bool] = []
    episode_ids: list[int] = []
    bar = tqdm(total=episodes, desc=f"random play {name}", disable=not progress)
    try:
        for episode in range(episodes):
            env.reset()
            s = spec.get_state(env)
            for _ in range(max_episode_steps):
                a = int(action_rng.randint(spec.n_actions))
                if exact:
                    ns, done = _exact_acrobot_step(s, a)
                else:
                    _, _, done, _, _ = env.step(a)
                    ns = spec.get_state(env)
                states.append(s)
                next_states.append(ns)
                actions.append(a)
                terminated.append(bool(done))
                episode_ids.append(episode)
                s = ns
                if done:
                    break
            else:
                raise RuntimeError(
                    f"{name} seed {seed}: episode {episode} did not terminate "
                    f"within {max_episode_steps} steps"
                )
            bar.update(1)
            bar.set_postfix(transitions=len(actions))
    finally:
        bar.close()
        env.close()

    term = np.asarray(terminated, dtype=bool)
    return Transitions(
        states=np.asarray(states, dtype=np.float64).reshape(-1, spec.state_dim),
        actions=np.asarray(actions, dtype=np.int64),
        rewards=spec.rewards(term),
        next_states=np.asarray(next_states, dtype=np.float64).reshape(-1, spec.state_dim),
        terminated=term,
        truncated=np.zeros(len(term), dtype=bool),
        episodes=np.asarray(episode_ids, dtype=np.int64),
    )
