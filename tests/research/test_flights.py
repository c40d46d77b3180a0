import numpy as np
import pytest

from research import flights
from research._study import GOAL, GOAL_RADIUS, LAST_SECOND, POSITION, VELOCITY, YAW


def resting(offsets: list[tuple[float, float, float]], steps: int = 2 * LAST_SECOND) -> np.ndarray:
    """Episodes ``(E, T, 16)`` at rest, each at its offset from a goal that differs per episode."""
    states = np.zeros((len(offsets), steps, 16))
    for k, offset in enumerate(offsets):
        goal = np.array([k, -k, 1.0])
        states[k, :, GOAL] = goal
        states[k, :, POSITION] = goal - np.array(offset)
    return states


def test_a_policy_resting_below_its_goals() -> None:
    states = resting([(0.0, 0.0, 0.02)] * 3 + [(0.1, 0.0, 0.0)])
    found = flights.offsets(states)
    assert found["offset"] == pytest.approx(0.02)
    assert found["below"] == pytest.approx(0.02)
    assert found["horizontal"] == pytest.approx(0.0)
    assert found["spread"] == pytest.approx(0.0)
    # one episode of four rests 10 cm off, outside the goal radius
    assert 0.1 > GOAL_RADIUS
    assert found["misses_resting_outside"] == 0.25
    assert found["misses_inside_on_average"] == 0.0


def test_the_heading_frame_bias_turns_with_the_yaw() -> None:
    states = resting([(0.03, 0.0, 0.0)] * 3)
    states[:, :, YAW] = np.pi / 2  # the world's x is the body's -y
    assert flights.offsets(states)["body_bias"] == pytest.approx(0.03)
    states = resting([(0.03, 0.0, 0.0), (-0.03, 0.0, 0.0), (0.03, 0.0, 0.0), (-0.03, 0.0, 0.0)])
    states[1::2, :, YAW] = np.pi  # turned round: the offset is the same in the body frame
    assert flights.offsets(states)["body_bias"] == pytest.approx(0.03)


def test_episodes_that_left_early_have_no_last_second() -> None:
    states = resting([(0.0, 0.0, 0.01), (0.0, 0.0, 0.5)])
    states[1, -10:] = np.nan
    assert flights.offsets(states)["offset"] == pytest.approx(0.01)


def test_approach_speeds_by_distance_band() -> None:
    states = np.zeros((1, 100, 16))
    states[0, :, GOAL] = [0.0, 0.0, 1.0]
    distance = np.linspace(0.6, 0.05, 100)
    states[0, :, POSITION] = np.stack([-distance, np.zeros(100), np.ones(100)], axis=1)
    speed = np.where(distance < 0.2, 0.1, 0.4)
    states[0, :, VELOCITY] = np.stack([speed, np.zeros(100), np.zeros(100)], axis=1)
    assert flights.approach_speeds(states) == {
        "closing_10_20cm": pytest.approx(0.1),
        "closing_20_50cm": pytest.approx(0.4),
    }
    assert np.isnan(flights.approach_speeds(states[:, :10])["closing_10_20cm"])
