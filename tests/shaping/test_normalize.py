"""Reward normalisation: the affine map, and Gymnasium's return-std rule per sub-environment."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.wrappers.utils import RunningMeanStd
from hypothesis import given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.errors import ShapingError
from stlreward.shaping import PartialSignalRecorder
from stlreward.shaping.normalize import AffineRewards, ReturnStdRewards


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-10, 10), min_size=1, max_size=60),
    st.floats(0.0, 0.999),
    st.lists(st.booleans(), min_size=60, max_size=60),
)
def test_return_std_equals_gymnasiums_running_mean_std_rule(
    rewards: list[float], gamma: float, ends: list[bool]
) -> None:
    rule = ReturnStdRewards(num_envs=1, gamma=gamma)
    out = rule(
        np.zeros(len(rewards), dtype=np.intp), np.array(rewards), np.array(ends[: len(rewards)])
    )
    stats, g, expected = RunningMeanStd(shape=()), 0.0, []
    for reward, end in zip(rewards, ends, strict=False):
        g = gamma * g + reward
        stats.update(np.array([g]))
        expected.append(reward / np.sqrt(stats.var + 1e-8))
        g = 0.0 if end else g
    np.testing.assert_allclose(out, expected, rtol=1e-9, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.floats(-5, 5), st.booleans()), max_size=40))
def test_return_std_of_interleaved_sub_environments_is_each_ones_own_sequence(
    steps: list[tuple[int, float, bool]],
) -> None:
    """Rewards of several sub-envs in any interleaving, over two deliveries: each reward is
    what the rule of its own sub-env alone gives at that point of its sequence."""
    rule, alone = ReturnStdRewards(num_envs=4, gamma=0.9), {}
    half = len(steps) // 2
    out = np.concatenate(
        [
            rule(
                np.array([e for e, _, _ in part], dtype=np.intp),
                np.array([r for _, r, _ in part]),
                np.array([d for _, _, d in part], dtype=bool),
            )
            for part in (steps[:half], steps[half:])
        ]
    )
    for i, (env, reward, end) in enumerate(steps):
        one = alone.setdefault(env, ReturnStdRewards(num_envs=1, gamma=0.9))
        expected = one(np.zeros(1, dtype=np.intp), np.array([reward]), np.array([end]))
        assert out[i] == pytest.approx(expected[0], rel=1e-12, abs=1e-15)


def test_return_std_keeps_sub_environments_apart_and_signs() -> None:
    rule = ReturnStdRewards(num_envs=2, gamma=0.9)
    rewards = np.array([1.0, 100.0, -2.0, 300.0])
    out = rule(np.array([0, 1, 0, 1]), rewards, np.zeros(4, dtype=bool))
    alone = ReturnStdRewards(num_envs=1, gamma=0.9)
    np.testing.assert_allclose(
        out[[0, 2]], alone(np.zeros(2, dtype=np.intp), rewards[[0, 2]], np.zeros(2, dtype=bool))
    )
    assert (np.sign(out) == np.sign(rewards)).all()


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-10, 10), min_size=1, max_size=40), st.integers(1, 50))
def test_return_std_with_memory_is_an_exponential_average_of_the_returns(
    rewards: list[float], memory: int
) -> None:
    """Up to ``memory`` steps it is the plain rule; after, each step weighs 1 / (memory + 1)."""
    rule = ReturnStdRewards(num_envs=1, gamma=0.5, memory=memory)
    out = rule(
        np.zeros(len(rewards), dtype=np.intp), np.array(rewards), np.zeros(len(rewards), bool)
    )
    mean, var, count, g = 0.0, 1.0, 1e-4, 0.0
    for k, reward in enumerate(rewards):
        g = 0.5 * g + reward
        count = min(count, memory)
        delta, total = g - mean, count + 1
        mean, var = mean + delta / total, (var * count + delta**2 * count / total) / total
        count = total
        assert out[k] == pytest.approx(reward / np.sqrt(var + 1e-8), rel=1e-9, abs=1e-12)
    plain = ReturnStdRewards(num_envs=1, gamma=0.5)
    head = min(len(rewards), memory)
    np.testing.assert_allclose(
        out[:head],
        plain(np.zeros(head, dtype=np.intp), np.array(rewards[:head]), np.zeros(head, bool)),
    )


def test_return_std_with_memory_forgets_the_first_crashes() -> None:
    """Crash-sized rewards, then ordinary ones: with memory the scale follows the ordinary
    returns again; without, the crashes keep the ordinary rewards near zero."""
    rewards = np.concatenate([np.full(100, -1000.0), np.full(5000, -0.01)])
    ends = np.zeros(len(rewards), dtype=bool)
    ends[9::10] = True  # ten-step episodes
    envs = np.zeros(len(rewards), dtype=np.intp)
    forgetting = ReturnStdRewards(1, 0.99, memory=200)(envs, rewards, ends)
    plain = ReturnStdRewards(1, 0.99)(envs, rewards, ends)
    assert abs(plain[-1]) < 1e-4
    assert abs(forgetting[-1]) > 100 * abs(plain[-1])


def test_affine_to_range_maps_the_ends() -> None:
    rule = AffineRewards.to_range((0.0, 1.0), (-10.0, 1.0))
    out = rule(np.zeros(3, dtype=np.intp), np.array([0.0, 0.5, 1.0]), np.zeros(3, dtype=bool))
    np.testing.assert_allclose(out, [-10.0, -4.5, 1.0])


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: AffineRewards(scale=-1.0), "scale must be positive"),
        (lambda: AffineRewards.to_range((0.0, np.inf), (0.0, 1.0)), "ranges must be finite"),
        (lambda: ReturnStdRewards(num_envs=0, gamma=0.9), "num_envs >= 1"),
        (lambda: ReturnStdRewards(num_envs=1, gamma=1.5), "gamma <= 1"),
        (lambda: ReturnStdRewards(num_envs=1, gamma=0.9, memory=0.5), "memory must be"),
    ],
)
def test_bad_normalisation_settings_are_refused(make: object, message: str) -> None:
    with pytest.raises(ShapingError, match=message):
        make()  # type: ignore[operator]


def test_the_recorder_delivers_normalised_rewards_after_the_terminal_reward() -> None:
    shaper = sr.BHNR("G(x < 1)", semantics="classical", terminal_reward=-5.0)
    plain = PartialSignalRecorder(shaper, {"x": 0}, partial_length=2)
    scaled = PartialSignalRecorder(
        shaper, {"x": 0}, partial_length=2, normalize=AffineRewards(scale=2.0, offset=1.0)
    )
    for x, terminated in ((0.0, False), (0.5, False), (0.25, True)):
        args = (np.array([[x]]), [terminated], [False])
        expected = plain.add(*args).rewards
        np.testing.assert_allclose(scaled.add(*args).rewards, 2.0 * expected + 1.0)
