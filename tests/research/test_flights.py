import numpy as np
import pytest

from research import flights
from research._study import (
    GOAL,
    GOAL_RADIUS,
    LAST_SECOND,
    POSITION,
    VELOCITY,
    YAW,
    learning_design,
)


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


class YawHolder:
    """A policy that commands a yaw torque of minus its observed yaw, and keeps what it saw."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        self.seen.append(obs)
        return np.outer(-obs[:, YAW], flights.TURN) / 4.0, None


def test_the_yaw_probe_reads_the_policy_at_its_goal_at_rest_under_the_studys_wrappers() -> None:
    config = learning_design()
    agent = YawHolder()
    torque = flights.yaw_torque(agent, config)  # type: ignore[arg-type]
    assert torque == pytest.approx(-flights.YAWS, abs=1e-6)
    (obs,) = agent.seen
    layout = config.env.observation_layout()
    assert obs.shape == (len(flights.YAWS), layout["error_integral"].stop)
    assert obs[:, layout["euler"]] == pytest.approx(
        np.stack([0 * flights.YAWS, 0 * flights.YAWS, flights.YAWS], axis=1), abs=1e-6
    )
    assert (obs[:, layout["position"]] == obs[:, layout["goal"]]).all()
    for still in ("velocity", "body_rate", "goal_relative", "rotor_speed", "heading_velocity"):
        assert obs[:, layout[still]] == pytest.approx(0.0, abs=1e-6), still
    for near in ("near_goal_error", "error_integral"):
        assert (obs[:, layout[near]] == 0.0).all(), near
