from typing import NamedTuple

import numpy as np
import pytest

from research import rewards
from research._study import GOAL, OMEGA, POSITION


class Flown(NamedTuple):
    states: np.ndarray
    lengths: np.ndarray


def at_goal(steps: int, rate: float) -> np.ndarray:
    """One episode ``(1, steps + 1, 16)`` at its goal, turning at ``rate`` rad/s about z."""
    states = np.zeros((1, steps + 1, 16))
    states[0, :, GOAL] = [0.0, 0.0, 1.0]
    states[0, :, POSITION] = [0.0, 0.0, 1.0]
    states[0, :, OMEGA] = [0.0, 0.0, rate]
    return states


def test_the_rate_conjunct_binds_where_the_quadrotor_turns_at_its_goal() -> None:
    found = rewards.binding(at_goal(300, rate=1.0))
    assert found["slices"] == 3
    np.testing.assert_allclose(found["slice_share"], [0.0, 1.0])
    np.testing.assert_allclose(found["step_share"], [0.0, 1.0])
    # reach: 5 cm to spare; rate: 1 rad/s against the 5 deg/s bound
    np.testing.assert_allclose(found["slice_minimum"], [0.05, np.radians(5) - 1.0])


def test_reach_binds_where_the_quadrotor_is_still() -> None:
    np.testing.assert_allclose(rewards.binding(at_goal(200, rate=0.0))["slice_share"], [1.0, 0.0])


def test_filtering_rewards_are_zero_where_classical_ones_are_negative() -> None:
    still, turning = at_goal(200, rate=0.0), at_goal(200, rate=1.0)
    shares = rewards.reward_shares(Flown(still, np.array([200])))
    assert shares["steps"] == 200
    assert shares["filtering_nonzero_share"] == shares["classical_positive_share"] == 1.0
    shares = rewards.reward_shares(Flown(turning, np.array([200])))
    assert shares["filtering_nonzero_share"] == shares["classical_positive_share"] == 0.0
    assert shares["filtering_mean"] == pytest.approx(0.0)
