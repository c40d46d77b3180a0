"""Physics of the batched quadrotor model (stlreward.envs._dynamics)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stlreward.envs import CRAZYFLIE_2, QuadrotorParams
from stlreward.envs._dynamics import (
    BODY_RATE,
    POSITION,
    QUATERNION,
    ROTOR_SPEED,
    STATE_DIM,
    apply_ground_contact,
    quaternion_to_euler,
    rk4_step,
    state_derivative,
)

from .utils import reference_derivative

DT = 0.005
P = CRAZYFLIE_2


def hover_state(altitude: float = 1.0, rotor_speed: float | None = None) -> np.ndarray:
    """A level, resting quadrotor as a batch of one, shape (17, 1)."""
    state = np.zeros((STATE_DIM, 1))
    state[2] = altitude
    state[6] = 1.0
    state[ROTOR_SPEED] = P.hover_rotor_speed if rotor_speed is None else rotor_speed
    return state


def run(state: np.ndarray, command: np.ndarray, steps: int) -> np.ndarray:
    for _ in range(steps):
        state = rk4_step(state, command, DT, P)
    return state


def test_hover_thrust_equals_weight() -> None:
    assert 4 * P.thrust_coefficient * P.hover_rotor_speed**2 == pytest.approx(P.mass * P.gravity)


def test_hover_stays_put_for_one_second() -> None:
    state = hover_state()
    command = np.full((4, 1), P.hover_rotor_speed)
    final = run(state, command, 200)
    np.testing.assert_allclose(final[POSITION, 0], [0.0, 0.0, 1.0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(final[BODY_RATE, 0], 0.0, atol=1e-12)


def test_free_fall_follows_half_g_t_squared() -> None:
    state = hover_state(altitude=100.0, rotor_speed=0.0)
    command = np.zeros((4, 1))
    for step in range(1, 201):
        state = rk4_step(state, command, DT, P)
        t = step * DT
        # RK4 is exact for a constant acceleration, so only rounding separates the two.
        assert state[2, 0] == pytest.approx(100.0 - 0.5 * P.gravity * t**2, abs=1e-9)
        assert state[5, 0] == pytest.approx(-P.gravity * t, abs=1e-9)
    np.testing.assert_allclose(state[0:2, 0], 0.0, atol=1e-15)


@pytest.mark.parametrize(
    ("faster", "axis"),
    [
        ((2, 3), 0),  # M3, M4 on the left (+y): roll, right side down, is positive p
        ((1, 2), 1),  # M2, M3 at the back (-x): pitch, nose down, is positive q
        ((1, 3), 2),  # M2, M4 spin clockwise: their reaction torque yaws positively, r > 0
    ],
    ids=["roll", "pitch", "yaw"],
)
def test_differential_thrust_turns_about_one_axis(faster: tuple[int, int], axis: int) -> None:
    """Two rotors up by delta thrust, the other two down by delta: only one body rate grows."""
    hover_thrust = P.mass * P.gravity / 4
    delta = 0.05 * hover_thrust
    thrust = np.full(4, hover_thrust - delta)
    thrust[list(faster)] = hover_thrust + delta
    speed = np.sqrt(thrust / P.thrust_coefficient)[:, None]
    state = hover_state(rotor_speed=0.0)
    state[ROTOR_SPEED] = speed
    steps = 20
    final = run(state, speed, steps)

    torque = {
        0: 4 * P.rotor_offset * delta,
        1: 4 * P.rotor_offset * delta,
        2: 4 * P.torque_to_thrust * delta,
    }[axis]
    expected_rate = torque / P.inertia[axis] * steps * DT
    rates = final[BODY_RATE, 0]
    assert rates[axis] == pytest.approx(expected_rate, rel=1e-9)
    others = [i for i in range(3) if i != axis]
    np.testing.assert_allclose(rates[others], 0.0, atol=1e-12 * expected_rate)
    angles = quaternion_to_euler(final[QUATERNION])[:, 0]
    assert angles[axis] > 0
    np.testing.assert_allclose(angles[others], 0.0, atol=1e-12)


def test_quaternion_stays_unit_over_a_long_random_run() -> None:
    rng = np.random.default_rng(3)
    state = np.repeat(hover_state(altitude=1e4), 8, axis=1)
    for _ in range(4000):
        command = rng.uniform(0.0, P.max_rotor_speed, size=(4, 8))
        state = rk4_step(state, command, DT, P)
        norms = np.sqrt(np.sum(state[QUATERNION] ** 2, axis=0))
        np.testing.assert_allclose(norms, 1.0, rtol=0, atol=1e-14)
    assert np.all(np.isfinite(state))


def test_body_rates_are_clipped_to_the_gyro_range() -> None:
    state = hover_state(rotor_speed=0.0)
    command = np.array([[0.0], [0.0], [P.max_rotor_speed], [P.max_rotor_speed]])
    final = run(state, command, 400)
    assert final[10, 0] == pytest.approx(P.max_body_rate)
    assert np.all(np.isfinite(final))


def test_derivative_matches_the_reference_equations() -> None:
    rng = np.random.default_rng(0)
    states = rng.normal(size=(STATE_DIM, 5))
    states[QUATERNION] /= np.linalg.norm(states[QUATERNION], axis=0)
    states[ROTOR_SPEED] = rng.uniform(0, P.max_rotor_speed, size=(4, 5))
    commands = rng.uniform(0, P.max_rotor_speed, size=(4, 5))
    ours = state_derivative(states, commands, P)
    for i in range(5):
        expected = reference_derivative(states[:, i], commands[:, i], P)
        np.testing.assert_allclose(ours[:, i], expected, rtol=1e-12, atol=1e-12)


def test_rk4_agrees_with_solve_ivp_over_one_second() -> None:
    """200 RK4 steps against DOP853 at rtol = atol = 1e-12 on the reference equations.

    The commands change every 10 steps (zero-order hold, as in the env). Measured errors are
    about 1e-7 in position and attitude and 1e-6 rad/s in body rate; the tolerances below leave
    a factor of about 10.
    """
    rng = np.random.default_rng(1)
    state = hover_state(altitude=50.0)
    state[3:6, 0] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    state[QUATERNION, 0] = quat / np.linalg.norm(quat)
    state[BODY_RATE, 0] = rng.uniform(-3, 3, 3)
    reference = state[:, 0].copy()
    for step in range(200):
        if step % 10 == 0:
            command = rng.uniform(0.55, 0.8, 4) * P.max_rotor_speed
        state = rk4_step(state, command[:, None], DT, P)
        solution = solve_ivp(
            lambda _t, y, c=command: reference_derivative(y, c, P),
            (0.0, DT),
            reference,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
        )
        reference = solution.y[:, -1]
    assert np.max(np.abs(state[BODY_RATE, 0])) < P.max_body_rate  # the clip never acted
    ours = state[:, 0]
    np.testing.assert_allclose(ours[0:3], reference[0:3], atol=2e-6)
    np.testing.assert_allclose(ours[3:6], reference[3:6], atol=5e-6)
    np.testing.assert_allclose(ours[6:10], reference[6:10], atol=2e-6)
    np.testing.assert_allclose(ours[10:13], reference[10:13], atol=2e-5)
    np.testing.assert_allclose(ours[13:17], reference[13:17], rtol=1e-6)


def test_ground_contact_stops_and_levels_the_quadrotor() -> None:
    state = hover_state(altitude=-0.01)
    state[3:6, 0] = [1.0, -2.0, -3.0]
    state[BODY_RATE, 0] = [1.0, 2.0, 3.0]
    yaw = 0.7
    roll = 0.3
    # roll about x, then yaw about z: q = q_yaw (x) q_roll
    state[QUATERNION, 0] = [
        math.cos(yaw / 2) * math.cos(roll / 2),
        math.cos(yaw / 2) * math.sin(roll / 2),
        math.sin(yaw / 2) * math.sin(roll / 2),
        math.sin(yaw / 2) * math.cos(roll / 2),
    ]
    airborne = hover_state(altitude=0.5)
    batch = np.concatenate((state, airborne), axis=1)
    contact = apply_ground_contact(batch)
    np.testing.assert_array_equal(contact, [True, False])
    assert batch[2, 0] == 0.0
    np.testing.assert_array_equal(batch[3:6, 0], 0.0)
    np.testing.assert_array_equal(batch[BODY_RATE, 0], 0.0)
    np.testing.assert_allclose(quaternion_to_euler(batch[QUATERNION, 0:1])[:, 0], [0, 0, yaw])
    np.testing.assert_array_equal(batch[:, 1], airborne[:, 0])


def test_euler_angles_of_single_axis_rotations() -> None:
    angle = 0.4
    c, s = math.cos(angle / 2), math.sin(angle / 2)
    quats = np.array([[c, s, 0, 0], [c, 0, s, 0], [c, 0, 0, s]]).T
    np.testing.assert_allclose(quaternion_to_euler(quats), angle * np.eye(3), atol=1e-15)


@pytest.mark.parametrize(
    ("field", "value"),
    [("mass", 0.0), ("arm_length", -0.1), ("motor_time_constant", math.nan)],
)
def test_params_reject_non_positive_values(field: str, value: float) -> None:
    kwargs = {
        "mass": 0.5,
        "inertia": (2e-3, 2e-3, 4e-3),
        "arm_length": 0.1,
        "thrust_coefficient": 1e-6,
        "torque_to_thrust": 0.01,
        "motor_time_constant": 0.02,
        "max_rotor_speed": 1500.0,
    }
    kwargs[field] = value
    with pytest.raises(ValueError, match=f"{field} must be a positive finite number, got"):
        QuadrotorParams(**kwargs)  # type: ignore[arg-type]


def test_params_reject_an_airframe_that_cannot_hover() -> None:
    with pytest.raises(ValueError, match="max_rotor_speed=1000.0 cannot lift the mass"):
        QuadrotorParams(
            mass=0.5,
            inertia=(2e-3, 2e-3, 4e-3),
            arm_length=0.1,
            thrust_coefficient=1e-6,
            torque_to_thrust=0.01,
            motor_time_constant=0.02,
            max_rotor_speed=1000.0,
        )
