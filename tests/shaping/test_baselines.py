"""Tests of the baselines against hand computations, delivered by the recorder."""

from __future__ import annotations

import numpy as np
import pytest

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
