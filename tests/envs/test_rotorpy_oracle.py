"""Differential test of the quadrotor physics against rotorpy's ``Multirotor``.

rotorpy (MIT, github.com/spencerfolk/rotorpy) is an independently written multirotor
simulator. Given the same airframe and the same motor speed commands, its rigid body must fly
the same trajectory as ours: that checks the equations, the rotor layout and spin, the
quaternion convention and the integrator at once, against code we did not write.

The parameter dict handed to rotorpy is built from our :class:`QuadrotorParams`, so the test
follows the env's numbers. Everything rotorpy models and we do not is switched off:
airframe drag, rotor drag, induced inflow, translational lift, blade flapping (``aero=False``
and zero coefficients), motor noise, and ground contact (rotorpy's ground model differs from
ours; every scenario stays airborne). rotorpy has no body-rate clip, so every scenario stays
below ours.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from stlreward.envs._dynamics import (
    BODY_RATE,
    CRAZYFLIE_2,
    POSITION,
    QUATERNION,
    ROTOR_SPEED,
    STATE_DIM,
    VELOCITY,
    QuadrotorParams,
    rk4_step,
)
from stlreward.envs.quadrotor_v0 import DT

from .utils import REACTION_TORQUE_SIGNS, ROTOR_POSITIONS

pytest.importorskip("rotorpy")

# Imported after the skip check, and not through importorskip, so that an installed rotorpy
# whose API moved fails loudly instead of skipping.
from rotorpy.vehicles.multirotor import Multirotor

FloatArray = NDArray[np.float64]

P = CRAZYFLIE_2
STEPS = 200  # 1 s at the env's 200 Hz

# rotorpy integrates each step with DOP853 at rtol = atol = 1e-12, so its trajectory is the
# exact solution of the ODE to far below these numbers; what is left is the discretisation
# error of our single RK4 step per 5 ms (global O(dt^4)). Over 1 s of flight the largest
# difference at any step, over all scenarios, measured 1.5e-7 m in position, 2.3e-7 m/s in
# velocity, 9.5e-8 in a quaternion component, 1.3e-6 rad/s in body rate and 5.9e-5 rad/s in
# rotor speed (of about 2000). The tolerances are about 10x those, to absorb rounding on other
# platforms and scipy versions, and still more than 100x below what a modelling mismatch
# gives: with rotorpy's k_m 1 % off, the yaw step's rate differs by 0.1 rad/s; with its mass or
# k_eta 0.1 % off, the hover drifts 5e-3 m; with M1 and M3 swapped or every spin flipped, the
# rates differ by more than 10 rad/s.
TOLERANCE = {"position": 2e-6, "velocity": 2e-6, "quaternion": 1e-6, "body rate": 2e-5}
ROTOR_SPEED_TOLERANCE = 1e-3


def rotorpy_params(params: QuadrotorParams) -> dict[str, Any]:
    """rotorpy's ``quad_params`` for our airframe, with every effect we do not model at zero.

    Rotor positions and spins come from the layout as ``tests/envs/utils.py`` writes it down
    independently of the simulator. rotorpy's ``k_m`` is a torque per (rad/s)^2, ours a torque
    per unit thrust, so ``k_m = k_f * kappa``. Its spin sign multiplies the reaction torque,
    which is -z for the counter-clockwise rotors M1 and M3.
    """
    offset = params.rotor_offset
    return {
        "mass": params.mass,
        "Ixx": params.inertia[0],
        "Iyy": params.inertia[1],
        "Izz": params.inertia[2],
        "Ixy": 0.0,
        "Ixz": 0.0,
        "Iyz": 0.0,
        "num_rotors": 4,
        "rotor_pos": {f"r{i + 1}": offset * pos for i, pos in enumerate(ROTOR_POSITIONS)},
        "rotor_directions": REACTION_TORQUE_SIGNS,
        "k_eta": params.thrust_coefficient,
        "k_m": params.thrust_coefficient * params.torque_to_thrust,
        "tau_m": params.motor_time_constant,
        "rotor_speed_min": 0.0,
        "rotor_speed_max": params.max_rotor_speed,
        "c_Dx": 0.0,
        "c_Dy": 0.0,
        "c_Dz": 0.0,
        "k_d": 0.0,
        "k_z": 0.0,
        "k_h": 0.0,
        "k_flap": 0.0,
        "motor_noise_std": 0.0,
    }


@dataclass(frozen=True)
class Scenario:
    """A start state (our layout, shape (17,)) and the motor commands of each step (STEPS, 4)."""

    name: str
    start: FloatArray
    commands: FloatArray


def start_state(
    altitude: float = 10.0,
    quaternion: tuple[float, float, float, float] | FloatArray = (1.0, 0.0, 0.0, 0.0),
    velocity: FloatArray | None = None,
    body_rate: FloatArray | None = None,
) -> FloatArray:
    """A state with the rotors at hover speed; high enough that no scenario reaches the ground."""
    state = np.zeros(STATE_DIM)
    state[2] = altitude
    state[QUATERNION] = quaternion
    if velocity is not None:
        state[VELOCITY] = velocity
    if body_rate is not None:
        state[BODY_RATE] = body_rate
    state[ROTOR_SPEED] = P.hover_rotor_speed
    return state


def differential_step(signs: list[float], delta: float) -> FloatArray:
    """Hover commands with ``signs * delta`` added from t = 0 on, shape (STEPS, 4)."""
    return np.tile(P.hover_rotor_speed + delta * np.asarray(signs), (STEPS, 1))


def random_scenario(seed: int) -> Scenario:
    """A tumbling start (any attitude, rates up to 3 rad/s) and a new random command every step.

    The commands stay between 50 % and 85 % of the maximum rotor speed (hover is 67 %): thrust
    about the weight on average, and body rates well under the clip.
    """
    rng = np.random.default_rng(seed)
    quaternion = rng.normal(size=4)
    quaternion /= np.linalg.norm(quaternion)
    start = start_state(
        quaternion=quaternion,
        velocity=rng.uniform(-1.0, 1.0, 3),
        body_rate=rng.uniform(-3.0, 3.0, 3),
    )
    commands = rng.uniform(0.5, 0.85, (STEPS, 4)) * P.max_rotor_speed
    return Scenario(f"random-{seed}", start, commands)


# Steps in rotor speed of 30 rad/s (roll, pitch) and 200 rad/s (yaw, about 10x less authority)
# spin the airframe up to about 17 and 12 rad/s in the second: a real tumble, under the clip.
SCENARIOS = [
    # Yawed by 1 rad, so that a scalar-first / scalar-last mix-up would tilt the thrust.
    Scenario(
        "hover",
        start_state(quaternion=(np.cos(0.5), 0.0, 0.0, np.sin(0.5))),
        np.full((STEPS, 4), P.hover_rotor_speed),
    ),
    Scenario("roll step", start_state(), differential_step([-1.0, -1.0, 1.0, 1.0], 30.0)),
    Scenario("pitch step", start_state(), differential_step([-1.0, 1.0, 1.0, -1.0], 30.0)),
    Scenario("yaw step", start_state(), differential_step([-1.0, 1.0, -1.0, 1.0], 200.0)),
    random_scenario(seed=0),
    random_scenario(seed=1),
]


def fly_ours(scenario: Scenario) -> FloatArray:
    """Our states after each step, shape (STEPS, 17), through the env's ``rk4_step``."""
    state = scenario.start[:, None].copy()
    trajectory = np.empty((STEPS, STATE_DIM))
    for k, command in enumerate(scenario.commands):
        state = rk4_step(state, command[:, None], DT, P)
        trajectory[k] = state[:, 0]
    return trajectory


def fly_rotorpy(scenario: Scenario) -> FloatArray:
    """rotorpy's states after each step, converted to our layout, shape (STEPS, 17)."""
    start = scenario.start
    w, x, y, z = start[QUATERNION]
    state = {
        "x": start[POSITION].copy(),
        "v": start[VELOCITY].copy(),
        # rotorpy's quaternions are scalar-last (x, y, z, w), ours scalar-first.
        "q": np.array([x, y, z, w]),
        "w": start[BODY_RATE].copy(),
        "wind": np.zeros(3),
        "rotor_speeds": start[ROTOR_SPEED].copy(),
    }
    vehicle = Multirotor(
        rotorpy_params(P),
        initial_state=state,
        control_abstraction="cmd_motor_speeds",
        aero=False,
        enable_ground=False,
        integrator_kwargs={"method": "DOP853", "rtol": 1e-12, "atol": 1e-12},
    )
    # rotorpy's gravity is a constant, not a parameter.
    assert vehicle.g == P.gravity
    trajectory = np.empty((STEPS, STATE_DIM))
    for k, command in enumerate(scenario.commands):
        state = vehicle.step(state, {"cmd_motor_speeds": command}, DT)
        q = state["q"]
        trajectory[k] = np.concatenate(
            (state["x"], state["v"], [q[3]], q[:3], state["w"], state["rotor_speeds"])
        )
    return trajectory


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[s.name for s in SCENARIOS])
def test_trajectory_matches_rotorpy(scenario: Scenario) -> None:
    ours = fly_ours(scenario)
    theirs = fly_rotorpy(scenario)

    # The scenario is one where both models apply: airborne, and under our body-rate clip.
    assert ours[:, 2].min() > 0.0
    assert np.abs(ours[:, BODY_RATE]).max() < 0.9 * P.max_body_rate

    # q and -q are the same attitude; take the sign of rotorpy's that is nearer ours.
    sign = np.sign(np.sum(ours[:, QUATERNION] * theirs[:, QUATERNION], axis=1, keepdims=True))
    theirs[:, QUATERNION] *= sign
    for name, rows in [
        ("position", POSITION),
        ("velocity", VELOCITY),
        ("quaternion", QUATERNION),
        ("body rate", BODY_RATE),
    ]:
        np.testing.assert_allclose(
            ours[:, rows], theirs[:, rows], rtol=0, atol=TOLERANCE[name], err_msg=name
        )
    np.testing.assert_allclose(
        ours[:, ROTOR_SPEED], theirs[:, ROTOR_SPEED], rtol=0, atol=ROTOR_SPEED_TOLERANCE
    )
