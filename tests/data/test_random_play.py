"""Legacy seeding and the paper's random-play datasets."""

from __future__ import annotations

import hashlib
import math
import platform
import warnings

import numpy as np
import pytest

from tdrg.data.legacy_seeding import legacy_np_random
from tdrg.data.random_play import exact_cos, exact_sin, random_play
from tdrg.data.transitions import Transitions
from tdrg.envs.classic import make_classic
from tests.helpers import episode_lengths

LIBM_MEASURED = (("glibc", "2.36"), "2.4")
"""(libc, numpy major.minor) on which libm Acrobot seed 190 gave 13838 samples and episode
lengths [691, 452, 540, 2576]; another libm or numpy build gives other sizes (16260 with SVML)."""


def libm_identity() -> tuple[tuple[str, str], str]:
    """The libc and numpy that Acrobot's libm-path sin/cos/pow come from here."""
    return platform.libc_ver(), ".".join(np.__version__.split(".")[:2])


def protocol_rng(seed: int) -> np.random.RandomState:
    """The protocol's algorithm written out independently of `legacy_np_random`."""
    h = hashlib.sha512(str(seed % 2**64).encode("utf8")).digest()[:8] + bytes(4)
    w = [int.from_bytes(h[4 * i : 4 * i + 4], "little") for i in range(3)]
    big = w[0] + w[1] * 2**32 + w[2] * 2**64
    digits = []
    while big:
        digits.append(big % 2**32)
        big //= 2**32
    rng = np.random.RandomState()
    rng.seed(digits or [0])
    return rng


@pytest.mark.parametrize("seed", [0, 100, 190, 550, 2**64 + 7])
def test_legacy_seeding_follows_protocol(seed: int) -> None:
    want = protocol_rng(seed).uniform(-0.05, 0.05, size=8)
    assert np.array_equal(legacy_np_random(seed).uniform(-0.05, 0.05, size=8), want)


def test_legacy_seeding_is_not_plain_randomstate() -> None:
    plain = np.random.RandomState(100).uniform(size=4)
    assert not np.array_equal(legacy_np_random(100).uniform(size=4), plain)
    assert np.array_equal(
        legacy_np_random(2**64 + 3).uniform(size=4), legacy_np_random(3).uniform(size=4)
    )
    with pytest.raises(ValueError):
        legacy_np_random(-1)


def check_structure(t: Transitions, name: str, episodes: int) -> None:
    """Shapes, dtypes, one terminal per episode (its last), chained states, paper rewards."""
    env = make_classic(name, obs_scale=False)
    n = len(t)
    assert t.states.shape == t.next_states.shape == (n, env.state_dim)
    assert t.states.dtype == t.next_states.dtype == np.float64
    assert t.actions.dtype == t.episodes.dtype == np.int64
    assert t.actions.min() >= 0 and t.actions.max() < env.n_actions
    assert not t.truncated.any() and t.truncated.dtype == bool
    ends = np.flatnonzero(np.diff(t.episodes, append=episodes))
    assert np.array_equal(np.flatnonzero(t.terminated), ends)
    assert np.array_equal(np.unique(t.episodes), np.arange(episodes))
    want_r = np.where(t.terminated, env.terminal_reward, env.step_reward)
    assert np.array_equal(t.rewards, want_r)
    same_episode = t.episodes[1:] == t.episodes[:-1]
    assert np.array_equal(t.states[1:][same_episode], t.next_states[:-1][same_episode])


@pytest.mark.parametrize(("name", "seed", "episodes"), [("cartpole", 100, 5), ("acrobot", 190, 1)])
def test_random_play_structure_and_determinism(name: str, seed: int, episodes: int) -> None:
    t = random_play(name, seed, episodes)
    check_structure(t, name, episodes)
    again = random_play(name, seed, episodes)
    for key, arr in t.arrays().items():
        assert np.array_equal(arr, again.arrays()[key]), key
    other = random_play(name, seed + 1, episodes)
    assert not np.array_equal(other.states[:1], t.states[:1])


def test_random_play_transitions_follow_simulate() -> None:
    for name, seed, episodes in [
        ("cartpole", 100, 10),
        ("mountaincar", 550, 1),
        ("acrobot", 190, 1),
    ]:
        t = random_play(name, seed, episodes)
        nxt, rewards, terminated = make_classic(name, obs_scale=False).simulate(t.states, t.actions)
        np.testing.assert_allclose(nxt, t.next_states, rtol=0, atol=1e-12)
        assert np.array_equal(terminated, t.terminated)
        assert np.array_equal(rewards, t.rewards)


def test_random_play_first_states_are_legacy_resets() -> None:
    """Episode starts come from the one legacy generator, never reseeded."""
    t = random_play("cartpole", 100, 3)
    rng = protocol_rng(100)
    starts = t.states[np.r_[0, np.flatnonzero(np.diff(t.episodes)) + 1]]
    want = np.array([rng.uniform(-0.05, 0.05, size=4) for _ in range(3)])
    assert np.array_equal(starts, want)
    actions = np.random.RandomState(100).randint(2, size=len(t))  # same stream as one at a time
    assert np.array_equal(t.actions, actions)


def test_cartpole_prefix_and_exact_math_ignored() -> None:
    t5 = random_play("cartpole", 100, 5)
    t10 = random_play("cartpole", 100, 10, exact_math=True, progress=True)
    assert np.array_equal(t10.states[: len(t5)], t5.states)
    assert episode_lengths(t10)[:5] == episode_lengths(t5)


def test_exact_acrobot_parts_from_libm_at_episode_four() -> None:
    """The paper's Acrobot lengths need correctly rounded math from the 4th episode on.

    Exact math is machine-independent: its lengths are asserted everywhere. Where libm and
    numpy are the ones measured, libm play has the same first three episode lengths and a
    different fourth; elsewhere that comparison is only reported.
    """
    exact = random_play("acrobot", 190, 4, exact_math=True)
    check_structure(exact, "acrobot", 4)
    assert episode_lengths(exact) == [691, 452, 540, 2149]
    libm = random_play("acrobot", 190, 4)  # same resets and actions, libm's sin/cos
    starts = np.r_[0, np.cumsum(episode_lengths(exact))[:-1]]
    libm_starts = np.r_[0, np.cumsum(episode_lengths(libm))[:-1]]
    assert np.array_equal(exact.states[starts], libm.states[libm_starts])
    np.testing.assert_allclose(exact.next_states[:50], libm.next_states[:50], atol=1e-12)
    lengths = episode_lengths(libm)
    if libm_identity() != LIBM_MEASURED:
        warnings.warn(f"libm Acrobot lengths {lengths} on {libm_identity()}", stacklevel=1)
        return
    assert lengths[:3] == episode_lengths(exact)[:3]  # the same episodes 1-3 ...
    assert lengths[3] != episode_lengths(exact)[3]  # ... and they part in the fourth
    assert lengths == [691, 452, 540, 2576]


def test_exact_sin_cos_are_correctly_rounded() -> None:
    # a near-midpoint case where mpmath's direct 53-bit sin rounds the wrong way
    assert exact_sin(-0.3005456421167718) == -0.2960414344677066
    xs = np.random.default_rng(0).uniform(-7, 7, 300).tolist()
    for x in xs:  # libm is within an ulp of the correctly rounded value
        assert abs(exact_sin(x) - math.sin(x)) <= math.ulp(math.sin(x))
        assert abs(exact_cos(x) - math.cos(x)) <= math.ulp(math.cos(x))
    assert exact_sin(0.0) == 0.0 and exact_cos(0.0) == 1.0


def test_episode_cap_raises() -> None:
    with pytest.raises(RuntimeError, match="did not terminate"):
        random_play("mountaincar", 550, 1, max_episode_steps=100)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "seed", "episodes", "exact", "size", "lengths"),
    [
        ("cartpole", 100, 100, False, 2184, None),
        ("mountaincar", 550, 3, False, 14826, [5161, 6985, 2680]),
        # libm-dependent: asserted only on the libm it was measured with (LIBM_MEASURED)
        ("acrobot", 190, 10, False, 13838, None),
        (
            "acrobot",
            190,
            10,
            True,
            13771,
            [691, 452, 540, 2149, 4408, 821, 843, 2360, 537, 970],
        ),
    ],
)
def test_paper_dataset_sizes(
    name: str, seed: int, episodes: int, exact: bool, size: int, lengths: list[int] | None
) -> None:
    t = random_play(name, seed, episodes, exact_math=exact)
    check_structure(t, name, episodes)
    if name == "acrobot" and not exact and libm_identity() != LIBM_MEASURED:
        warnings.warn(f"libm Acrobot: {len(t)} samples on {libm_identity()}", stacklevel=1)
        return
    assert len(t) == size
    if lengths is not None:
        assert episode_lengths(t) == lengths
