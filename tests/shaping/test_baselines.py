"""Tests of the baselines against hand computations, delivered by the recorder."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.errors import ShapingError
from stlreward.shaping import (
    EnvReward,
    EpisodeRobustness,
    PartialSignalRecorder,
    PastWindowRobustness,
)


def _run(shaper, xs, ends, env_rewards=None):
    """Feed one sub-env the samples ``xs``; ``ends[t]`` is "", "term" or "trunc"."""
    recorder = PartialSignalRecorder(shaper, {"x": 0}, 1)
    out = []
    for t, x in enumerate(xs):
        delivery = recorder.add(
            np.array([[x]]),
            [ends[t] == "term"],
            [ends[t] == "trunc"],
            env_rewards=None if env_rewards is None else [env_rewards[t]],
        )
        assert [step.payload for step in delivery] == [t]  # on arrival, every step
        out.append(float(delivery.rewards[0]))
    return out


XS = [3.0, 1.0, 2.0, 5.0, -1.0, 4.0]
ENDS = ["", "", "term", "", "trunc", ""]  # episodes: [3, 1, 2] [5, -1] [4]


def test_env_reward_is_the_environment_reward():
    rewards = [1.0, 1.0, -10.0, 1.0, 1.0, 1.0]
    assert _run(EnvReward(), XS, ENDS, rewards) == rewards
    assert _run(EnvReward(terminal_reward=-3), XS, ENDS, rewards) == [1, 1, -3, 1, 1, 1]


def test_episode_robustness_is_given_at_the_last_step():
    # classical G(x > 0) over an episode: its minimum
    assert _run(EpisodeRobustness("G(x > 0)", "classical"), XS, ENDS) == [0, 0, 1.0, 0, -1.0, 0]
    # filtering F(x > 2): the share of the episode's steps with x > 2
    shaper = EpisodeRobustness("F(x > 2)", "filtering")
    assert _run(shaper, XS, ENDS) == pytest.approx([0, 0, 1 / 3, 0, 1 / 2, 0])


def test_past_window_robustness_looks_back_w_steps_within_the_episode():
    shaper = PastWindowRobustness("G(x > 0)", 2, "classical", terminal_reward=None)
    # windows: [3] [3,1] [1,2] | [5] [5,-1] | [4]
    assert _run(shaper, XS, ENDS) == [3.0, 1.0, 1.0, 5.0, -1.0, 4.0]
    # evaluated at the window's start: F[0,1](x > 2) on [3, 1] holds at 3
    shaper = PastWindowRobustness("F[0,1](x > 2)", 2, "classical", terminal_reward=-7.0)
    assert _run(shaper, XS, ENDS) == [1.0, 1.0, -7.0, 3.0, 3.0, 2.0]


def test_past_window_defaults_to_the_worst_terminal_reward_and_filtering():
    shaper = PastWindowRobustness("G(x > 0)", 3)
    assert _run(shaper, XS, ENDS) == [1.0, 1.0, 0.0, 1.0, 0.0, 1.0]


def test_infinite_robustness_becomes_the_nonfinite_reward():
    # F[2,3] past the window's end is -inf under classical semantics
    shaper = PastWindowRobustness(
        "F[2,3](x > 0)", 2, "classical", terminal_reward=None, nonfinite_reward=-0.5
    )
    assert _run(shaper, [1.0, 2.0], ["", ""]) == [-0.5, -0.5]


def test_bad_options_are_refused_with_the_value():
    with pytest.raises(ShapingError, match="window must be a positive number of steps, received 0"):
        PastWindowRobustness("G(x > 0)", 0)
    with pytest.raises(ShapingError, match="nonfinite_reward must be finite, received inf"):
        EpisodeRobustness("G(x > 0)", nonfinite_reward=float("inf"))


def _direct(spec, semantics, xs, ends, window):
    """Per step of one sub-env: ρ(spec, the window ending there, 0), the episode cut in front,
    or None where the shaper gives nothing (TLTL's running steps)."""
    out, start = [], 0
    for t in range(len(xs)):
        first = start if window is None else max(start, t - window + 1)
        if window is None and not ends[t]:
            out.append(None)
        else:
            trace = {"x": np.asarray(xs[first : t + 1], dtype=float)}
            out.append(float(sr.robustness(spec, trace, semantics)[0]))
        if ends[t]:
            start = t + 1
    return out


@settings(max_examples=60, deadline=None)
@given(
    spec=st.sampled_from(
        ["G(x > 0)", "F[0,3](x > 1) & G[1,2](x < 2)", "G(x > 0 -> O[0,2](x > 1))"]
    ),
    semantics=st.sampled_from(["classical", "filtering"]),
    window=st.sampled_from([None, 1, 3, 8]),
    k=st.integers(1, 5),
    seed=st.integers(0, 10_000),
)
def test_windows_of_many_lengths_in_one_batch_get_their_own_robustness(
    spec, semantics, window, k, seed
):
    """Several sub-envs whose episodes end at different lengths within one batch of K steps:
    each reward is that of its own window, whether the spec looks back (one evaluation per
    length) or not (one evaluation of right-aligned windows)."""
    rng = np.random.default_rng(seed)
    n, steps = 3, 20
    xs = rng.choice([-1.0, 0.5, 1.5, 3.0], size=(steps, n))
    terminated = rng.random((steps, n)) < 0.2
    shaper = (
        EpisodeRobustness(spec, semantics, terminal_reward=None)
        if window is None
        else PastWindowRobustness(spec, window, semantics, terminal_reward=None)
    )
    assert shaper.plan.looks_back == ("O[" in spec)
    recorder = PartialSignalRecorder(shaper, {"x": 0}, n)
    got: list[list[float | None]] = [[None] * steps for _ in range(n)]
    for first in range(0, steps, k):
        rows = slice(first, min(first + k, steps))
        delivery = recorder.add_steps(
            xs[rows, :, None], terminated[rows], np.zeros_like(terminated[rows])
        )
        for env, step, reward in zip(
            delivery.envs, delivery.payloads, delivery.rewards, strict=True
        ):
            ends_here = terminated[step, env] or window is not None
            got[env][step] = float(reward) if ends_here else None
    for env in range(n):
        expected = _direct(spec, semantics, xs[:, env], terminated[:, env], window)
        assert [g is None for g in got[env]] == [e is None for e in expected]
        pairs = [(g, e) for g, e in zip(got[env], expected, strict=True) if e is not None]
        assert [g for g, _ in pairs] == pytest.approx([e for _, e in pairs], rel=1e-12)
