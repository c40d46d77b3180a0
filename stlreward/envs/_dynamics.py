"""Batched rigid-body quadrotor dynamics: the physics behind ``stlreward/Quadrotor-v0``.

Everything here works on a batch of N quadrotors at once, with no Python loop over them. The
state of the batch is one float64 array of shape ``(STATE_DIM, N)``: one *row* per state
component, so that each component is a contiguous length-N vector and every arithmetic
operation below is a single NumPy call on it (the column layout ``(N, STATE_DIM)`` would make
each component a strided view and cost about a third more per step).

State rows (world frame z up; body frame x forward, y left, z up):

===========  ==========  ========================================================
rows         name        meaning
===========  ==========  ========================================================
0:3          position    centre of mass in the world frame [m]
3:6          velocity    linear velocity in the world frame [m/s]
6:10         quaternion  attitude, body to world, scalar first (w, x, y, z)
10:13        body rate   angular velocity in the body frame (p, q, r) [rad/s]
13:17        rotor speed speed of rotors M1..M4 [rad/s]
===========  ==========  ========================================================

Continuous dynamics (no aerodynamic drag on the airframe, no rotor gyroscopic effects):

* ``p' = v``
* ``v' = -g e_z + R(q) (0, 0, sum f_i) / m`` with rotor thrust ``f_i = k_f Omega_i^2``
* ``q' = q (x) (0, omega) / 2``
* ``J omega' = tau - omega x J omega`` with ``tau_x = l (-f_1 - f_2 + f_3 + f_4)``,
  ``tau_y = l (-f_1 + f_2 + f_3 - f_4)``, ``tau_z = kappa (-f_1 + f_2 - f_3 + f_4)``, where
  ``l`` is the rotor's offset along each body axis (arm length / sqrt 2, X configuration) and
  ``kappa = k_m / k_f`` the rotor drag torque per unit thrust
* ``Omega_i' = (Omega_cmd_i - Omega_i) / tau_m`` (first-order motor)

Rotor layout and spin follow the Crazyflie 2.x firmware's mixer (``power_distribution``):
M1 front right (+x, -y), M2 back right (-x, -y), M3 back left (-x, +y), M4 front left (+x, +y);
M1 and M3 spin counter-clockwise seen from above (reaction torque -z), M2 and M4 clockwise (+z).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from stlreward.envs._checks import positive_number
from stlreward.errors import EnvError

__all__ = [
    "STATE_DIM",
    "POSITION",
    "VELOCITY",
    "QUATERNION",
    "BODY_RATE",
    "ROTOR_SPEED",
    "QuadrotorParams",
    "CRAZYFLIE_2",
    "state_derivative",
    "rk4_step",
    "apply_ground_contact",
    "quaternion_to_euler",
    "row_norm",
]

STATE_DIM = 17
POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
QUATERNION = slice(6, 10)
BODY_RATE = slice(10, 13)
ROTOR_SPEED = slice(13, 17)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters of an X-configuration quadrotor.

    The default instance :data:`CRAZYFLIE_2` documents where each number comes from.

    Args:
        mass: total mass [kg].
        inertia: principal moments of inertia (Ixx, Iyy, Izz) [kg m^2]; the body axes are taken
            as principal axes.
        arm_length: distance from the centre of mass to each rotor axis [m].
        thrust_coefficient: k_f in f = k_f Omega^2 [N / (rad/s)^2].
        torque_to_thrust: kappa = k_m / k_f, rotor drag torque per unit thrust [m].
        motor_time_constant: tau_m of the first-order rotor speed response [s].
        max_rotor_speed: highest commanded rotor speed [rad/s]; the lowest is 0.
        max_body_rate: each body-rate component is clipped to +-this after a step [rad/s].
        gravity: gravitational acceleration [m/s^2].

    Raises:
        EnvError: if a parameter is not a positive finite number.

    Example:
        >>> params = QuadrotorParams(mass=0.5, inertia=(2e-3, 2e-3, 4e-3), arm_length=0.1,
        ...                          thrust_coefficient=1e-6, torque_to_thrust=0.01,
        ...                          motor_time_constant=0.02, max_rotor_speed=1500.0)
        >>> round(params.hover_rotor_speed, 1)
        1107.4
    """

    mass: float
    inertia: tuple[float, float, float]
    arm_length: float
    thrust_coefficient: float
    torque_to_thrust: float
    motor_time_constant: float
    max_rotor_speed: float
    max_body_rate: float = math.radians(2000.0)
    gravity: float = 9.81

    def __post_init__(self) -> None:
        inertia = self.inertia
        ordered = isinstance(inertia, Sequence) and not isinstance(inertia, str | bytes)
        if not (ordered or isinstance(inertia, np.ndarray)) or len(inertia) != 3:
            raise EnvError(f"inertia must have 3 entries (Ixx, Iyy, Izz), got {inertia!r}")
        for i, value in enumerate(inertia):
            positive_number(f"inertia[{i}]", value)
        object.__setattr__(self, "inertia", tuple(float(i) for i in inertia))
        named = {
            "mass": self.mass,
            "arm_length": self.arm_length,
            "thrust_coefficient": self.thrust_coefficient,
            "torque_to_thrust": self.torque_to_thrust,
            "motor_time_constant": self.motor_time_constant,
            "max_rotor_speed": self.max_rotor_speed,
            "max_body_rate": self.max_body_rate,
            "gravity": self.gravity,
        }
        for name, value in named.items():
            positive_number(name, value)
        if self.hover_rotor_speed >= self.max_rotor_speed:
            raise EnvError(
                f"max_rotor_speed={self.max_rotor_speed!r} cannot lift the mass: hovering needs "
                f"{self.hover_rotor_speed:.1f} rad/s"
            )

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed at which the four thrusts together equal the weight [rad/s]."""
        return math.sqrt(self.mass * self.gravity / (4.0 * self.thrust_coefficient))

    @property
    def rotor_offset(self) -> float:
        """Offset of each rotor along the body x and y axes, arm_length / sqrt(2) [m]."""
        return self.arm_length / math.sqrt(2.0)


CRAZYFLIE_2 = QuadrotorParams(
    # Take-off mass with battery (Bitcraze Crazyflie 2.0 datasheet: 27 g).
    mass=0.027,
    # Diagonal of the inertia tensor identified by Foerster (2015), as reproduced in Bitcraze's
    # crazyflie-firmware and crazyflie-simulation; the off-diagonal terms (up to 1.8e-6, about
    # 11 % of the smallest diagonal term) are dropped so that the body axes are principal axes.
    inertia=(16.571710e-6, 16.655602e-6, 29.261652e-6),
    # Half of the 92 mm motor-to-motor diagonal (Bitcraze datasheet; firmware ARM_LENGTH).
    arm_length=0.046,
    # Least-squares fit through the origin of per-rotor thrust (total / 4) against Omega^2 on
    # Bitcraze's thrust stand table (wiki "PWM to thrust", rows 0 .. 56.25 % PWM).
    thrust_coefficient=2.14e-8,
    # Foerster (2015): drag torque = 0.005964552 m x thrust (firmware THRUST_TO_TORQUE).
    torque_to_thrust=0.005964552,
    # Bitcraze "Measuring propeller RPM, part 3": a full-thrust step takes the rotor from 0 to
    # about 25 krpm in about 180 ms, i.e. about 3 time constants of a first-order lag.
    motor_time_constant=0.06,
    # About 25 000 rpm at full PWM (same Bitcraze measurement).
    max_rotor_speed=2618.0,
    # +-2000 deg/s, the full-scale range of the Crazyflie 2.x gyroscopes; see rk4_step.
    max_body_rate=math.radians(2000.0),
    gravity=9.81,
)
"""Parameters of a Bitcraze Crazyflie 2.x nano quadrotor (27 g, 92 mm).

Hover speed 1760 rad/s (67 % of the maximum), thrust-to-weight ratio 2.2. Sources, cited per
value in the comments above and in ``docs/envs/quadrotor.md``:

* J. Foerster, "System Identification of the Crazyflie 2.0 Nano Quadrocopter", Bachelor
  thesis, ETH Zurich (IDSC), 2015: inertia and drag torque per thrust, as reproduced in
  Bitcraze's crazyflie-firmware (whose constants are "based on Julian Foerster's System
  Identification") and crazyflie-simulation; the thesis PDF itself was not consulted.
* Bitcraze, Crazyflie 2.0 / 2.1 datasheets: mass, motor-to-motor diagonal, gyroscope range.
* Bitcraze, "PWM to thrust" thrust-stand table (crazyflie-firmware docs) and "Measuring
  propeller RPM, part 3" (blog, 2015): thrust coefficient, maximum rotor speed, motor lag.
"""


def state_derivative(
    state: FloatArray, rotor_command: FloatArray, params: QuadrotorParams
) -> FloatArray:
    """Time derivative of the state under constant rotor speed commands.

    Args:
        state: batch state, shape ``(STATE_DIM, N)``.
        rotor_command: commanded rotor speeds, shape ``(4, N)`` [rad/s].
        params: the airframe.

    Returns:
        The derivative, shape ``(STATE_DIM, N)``, a new array.
    """
    out = np.empty_like(state)
    qw, qx, qy, qz = state[6], state[7], state[8], state[9]
    p, q, r = state[10], state[11], state[12]
    rotor = state[ROTOR_SPEED]
    # shape: [4, N]
    thrust = params.thrust_coefficient * (rotor * rotor)
    f1, f2, f3, f4 = thrust[0], thrust[1], thrust[2], thrust[3]
    accel = (f1 + f2 + f3 + f4) / params.mass

    out[POSITION] = state[VELOCITY]
    # Thrust acts along the body z axis: the third column of R(q).
    out[3] = 2.0 * (qx * qz + qw * qy) * accel
    out[4] = 2.0 * (qy * qz - qw * qx) * accel
    out[5] = (1.0 - 2.0 * (qx * qx + qy * qy)) * accel - params.gravity

    out[6] = -0.5 * (qx * p + qy * q + qz * r)
    out[7] = 0.5 * (qw * p + qy * r - qz * q)
    out[8] = 0.5 * (qw * q + qz * p - qx * r)
    out[9] = 0.5 * (qw * r + qx * q - qy * p)

    ixx, iyy, izz = params.inertia
    offset = params.rotor_offset
    tau_x = offset * (f3 + f4 - f1 - f2)
    tau_y = offset * (f2 + f3 - f1 - f4)
    tau_z = params.torque_to_thrust * (f2 + f4 - f1 - f3)
    # Euler's equations for principal axes: J omega' = tau - omega x (J omega).
    out[10] = (tau_x - (izz - iyy) * q * r) / ixx
    out[11] = (tau_y - (ixx - izz) * r * p) / iyy
    out[12] = (tau_z - (iyy - ixx) * p * q) / izz

    out[ROTOR_SPEED] = (rotor_command - rotor) / params.motor_time_constant
    return out


def rk4_step(
    state: FloatArray, rotor_command: FloatArray, dt: float, params: QuadrotorParams
) -> FloatArray:
    """Advance the batch by one step of classical fourth-order Runge-Kutta.

    The rotor commands are held constant over the step (zero-order hold). After the step the
    quaternion is renormalised (a projection onto the unit sphere; RK4 alone drifts off it by
    O(dt^5) per step) and each body rate is clipped to +-``params.max_body_rate``. The clip
    stands in for the rotational aerodynamic damping that this model leaves out: without it a
    policy that holds full differential thrust spins the airframe up without bound (about
    580 rad/s^2 in roll for the Crazyflie), and the fixed-step integrator loses accuracy and
    then stability once ``omega * dt`` approaches 1. At the Crazyflie's 2000 deg/s limit and
    dt = 5 ms, ``omega * dt`` is 0.17 rad, well inside RK4's accurate range.

    Args:
        state: batch state, shape ``(STATE_DIM, N)``; not modified.
        rotor_command: commanded rotor speeds, shape ``(4, N)`` [rad/s], already within
            ``[0, params.max_rotor_speed]``.
        dt: step length [s].
        params: the airframe.

    Returns:
        The state after the step, shape ``(STATE_DIM, N)``, a new array.
    """
    k1 = state_derivative(state, rotor_command, params)
    k2 = state_derivative(state + (0.5 * dt) * k1, rotor_command, params)
    k3 = state_derivative(state + (0.5 * dt) * k2, rotor_command, params)
    k4 = state_derivative(state + dt * k3, rotor_command, params)
    new = state + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
    quat = new[QUATERNION]
    quat /= np.sqrt(np.sum(quat * quat, axis=0))
    np.clip(new[BODY_RATE], -params.max_body_rate, params.max_body_rate, out=new[BODY_RATE])
    return new


def apply_ground_contact(state: FloatArray) -> NDArray[np.bool_]:
    """Resolve contact with the ground plane z = 0, in place.

    Contact is inelastic and without sliding: a quadrotor at or below the plane is put back on
    it, its velocity's downward and horizontal parts and its body rates are set to zero, and
    its attitude is levelled with its yaw kept (it lies flat, and can take off again). A
    quadrotor that rests on the ground under less thrust than its weight is therefore in
    contact at every step.

    Args:
        state: batch state, shape ``(STATE_DIM, N)``; modified where in contact.

    Returns:
        Boolean mask of the quadrotors in contact, shape ``(N,)``.
    """
    contact: NDArray[np.bool_] = state[2] <= 0.0
    if contact.any():
        hit = state[:, contact]
        hit[2] = 0.0
        hit[3:5] = 0.0
        hit[5] = np.maximum(hit[5], 0.0)
        hit[BODY_RATE] = 0.0
        yaw = quaternion_to_euler(hit[QUATERNION])[2]
        hit[6] = np.cos(0.5 * yaw)
        hit[7:9] = 0.0
        hit[9] = np.sin(0.5 * yaw)
        state[:, contact] = hit
    return contact


def quaternion_to_euler(quat: FloatArray) -> FloatArray:
    """Roll, pitch and yaw (intrinsic z-y'-x'' Tait-Bryan angles) of unit quaternions.

    Args:
        quat: quaternions (w, x, y, z), shape ``(4, N)``.

    Returns:
        Angles (roll, pitch, yaw), shape ``(3, N)`` [rad]; roll and yaw in [-pi, pi], pitch in
        [-pi/2, pi/2].
    """
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    # The clip keeps arcsin defined where rounding pushes |sin pitch| just past 1.
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack((roll, pitch, yaw))


def row_norm(rows: FloatArray) -> FloatArray:
    """Euclidean norm over the first axis of ``rows`` (shape ``(k, N)``), shape ``(N,)``.

    Written out, not ``np.linalg.norm``, so that each quadrotor's value does not depend on N.
    """
    result: FloatArray = np.sqrt(np.sum(rows * rows, axis=0))
    return result
