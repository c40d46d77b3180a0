"""RecorderGroup: each block delivers what its recorder alone would, in group indices."""

from __future__ import annotations

import numpy as np
import pytest

import stlreward as sr
from stlreward.errors import ShapingError, SignalShapeError, SignalValueError, UsageError
from stlreward.shaping import (
    EnvReward,
    EpisodeRobustness,
    PartialSignalRecorder,
    RecorderGroup,
    RewardStatistics,
)
from stlreward.shaping.normalize import ReturnStdRewards

SPEC = "G(F[0,2](x > 0) & (y < 1))"
SIZES = (2, 1, 3, 2)
SIGNALS = {"x": 0, "y": 1}


def _recorders() -> list[PartialSignalRecorder]:
    """Blocks of every kind of delivery: on arrival with the env's reward (and statistics
    judging by SPEC), slices with a terminal reward, normalised slices, whole episodes."""
    bhnr = sr.BHNR(SPEC, "smooth", terminal_reward=None)
    return [
        PartialSignalRecorder(
            EnvReward(), SIGNALS, SIZES[0], statistics=RewardStatistics(SPEC, 1.0)
        ),
        PartialSignalRecorder(
            sr.BHNR(SPEC, "classical", terminal_reward=-3.0), SIGNALS, SIZES[1], partial_length=4
        ),
        PartialSignalRecorder(
            bhnr,
            SIGNALS,
            SIZES[2],
            partial_length=3,
            normalize=ReturnStdRewards(SIZES[2], 0.9),
            statistics=RewardStatistics.for_shaper(bhnr),
        ),
        PartialSignalRecorder(EpisodeRobustness(SPEC, "classical"), SIGNALS, SIZES[3]),
    ]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_each_block_delivers_what_its_recorder_alone_does(seed: int) -> None:
    rng = np.random.default_rng(seed)
    total, steps = sum(SIZES), 80  # episodes of about 20 steps: longer than any ring but one
    obs = rng.normal(size=(steps, total, 2))
    terminated = rng.random((steps, total)) < 0.03
    truncated = ~terminated & (rng.random((steps, total)) < 0.02)
    rewards = rng.normal(size=(steps, total))
    group, alone = RecorderGroup(_recorders()), _recorders()
    assert group.num_envs == total
    got, expected = {}, {}
    starts = np.cumsum((0, *SIZES))
    for chunk in range(0, steps, 7):
        part = slice(chunk, chunk + 7)
        delivery = group.add_steps(
            obs[part],
            terminated[part],
            truncated[part],
            env_rewards=rewards[part],
            payloads=np.arange(steps)[part],
        )
        got.update({(s.env, s.payload): (s.reward, s.terminated) for s in delivery})
        for recorder, start in zip(alone, starts, strict=False):
            block = slice(start, start + recorder.num_envs)
            delivery = recorder.add_steps(
                obs[part, block],
                terminated[part, block],
                truncated[part, block],
                env_rewards=rewards[part, block],
                payloads=np.arange(steps)[part],
            )
            expected.update(
                {(s.env + start, s.payload): (s.reward, s.terminated) for s in delivery}
            )
        assert group.pending.tolist() == np.concatenate([r.pending for r in alone]).tolist()
    flushed = group.flush([1, 2, 5, 7], end_episodes=True)  # one of each block
    got.update({(s.env, s.payload): (s.reward, s.terminated) for s in flushed})
    for recorder, start, env in zip(alone, starts, (1, 0, 2, 1), strict=False):
        flushed = recorder.flush([env], end_episodes=True)
        expected.update({(s.env + start, s.payload): (s.reward, s.terminated) for s in flushed})
    assert got.keys() == expected.keys()
    for key, (reward, terminated) in got.items():
        assert reward == pytest.approx(expected[key][0], rel=1e-12, abs=1e-12), key
        assert terminated == expected[key][1]
    assert group.pending.tolist() == np.concatenate([r.pending for r in alone]).tolist()
    for mine, theirs in zip(group.recorders, alone, strict=True):
        if theirs.statistics is not None:
            assert mine.statistics is not None
            assert mine.statistics.summary() == pytest.approx(theirs.statistics.summary())
    assert group.max_delay == 3  # BHNR with tau_p = 4 waits for 3 more steps


def test_a_group_refuses_infos_and_emptiness() -> None:
    with pytest.raises(UsageError, match="at least one"):
        RecorderGroup([])
    group = RecorderGroup(_recorders())
    n = group.num_envs
    with pytest.raises(UsageError, match="observations only"):
        group.add_steps(np.zeros((1, n, 2)), np.zeros((1, n), bool), np.zeros((1, n), bool), [{}])


def test_a_group_refuses_recorders_of_different_observation_layouts() -> None:
    other = PartialSignalRecorder(EnvReward(), {"x": 1, "y": 0}, 1)
    with pytest.raises(UsageError, match="recorder 1 .* signal maps must be equal"):
        RecorderGroup([_recorders()[0], other])


def test_bad_steps_fail_with_the_group_position_named() -> None:
    group = RecorderGroup(_recorders())
    n, no = group.num_envs, np.zeros((2, group.num_envs), bool)
    rewards = np.zeros((2, n))
    with pytest.raises(SignalShapeError, match=f"leading shape \\(2, {n}\\)"):
        group.add_steps(np.zeros((2, n - 1, 2)), no, no, env_rewards=rewards)
    with pytest.raises(ShapingError, match="terminated needs shape"):
        group.add_steps(np.zeros((2, n, 2)), no[:1], no, env_rewards=rewards)
    with pytest.raises(ShapingError, match="needs env_rewards"):
        group.add_steps(np.zeros((2, n, 2)), no, no)
    obs = np.zeros((2, n, 2))
    obs[1, 4, 0] = np.nan
    with pytest.raises(SignalValueError, match="step 1 of sub-environment 4"):
        group.add_steps(obs, no, no, env_rewards=rewards)
