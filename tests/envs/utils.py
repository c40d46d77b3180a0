"""Shared helpers for the environment tests: an independent model of the quadrotor equations."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from stlreward.envs import QuadrotorParams

ENV_ID = "stlreward/Quadrotor-v0"
SEED = 42

# Rotor positions (body frame, per unit rotor offset) and spin signs of M1..M4, written down
# again from the documented layout rather than imported, so that a sign error in the simulator's
# mixer shows up as a disagreement.
ROTOR_POSITIONS = np.array([[1.0, -1.0, 0.0], [-1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
REACTION_TORQUE_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0])


def reference_derivative(
    state: NDArray[np.float64], command: NDArray[np.float64], params: QuadrotorParams
) -> NDArray[np.float64]:
    """The continuous dynamics of one quadrotor, from rotation matrices and cross products.

    Args:
        state: one state, shape (17,), layout as in ``stlreward.envs._dynamics``.
        command: commanded rotor speeds, shape (4,).
        params: the airframe.
    """
    velocity, quat, omega, rotor = state[3:6], state[6:10], state[10:13], state[13:17]
    w, x, y, z = quat
    # scipy's quaternions are scalar-last; it normalises, which is harmless at unit norm.
    rotation = Rotation.from_quat([x, y, z, w]).as_matrix()
    thrusts = params.thrust_coefficient * rotor**2
    force_body = np.array([0.0, 0.0, thrusts.sum()])
    accel = rotation @ force_body / params.mass - np.array([0.0, 0.0, params.gravity])
    positions = ROTOR_POSITIONS * params.rotor_offset
    torque = sum(np.cross(r, [0.0, 0.0, f]) for r, f in zip(positions, thrusts, strict=True))
    torque = torque + np.array(
        [0.0, 0.0, params.torque_to_thrust * REACTION_TORQUE_SIGNS @ thrusts]
    )
    inertia = np.diag(params.inertia)
    omega_dot = np.linalg.solve(inertia, torque - np.cross(omega, inertia @ omega))
    # q' = 1/2 q (x) (0, omega), Hamilton product written as a matrix acting on (0, omega).
    left = np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])
    quat_dot = 0.5 * left @ np.concatenate(([0.0], omega))
    rotor_dot = (command - rotor) / params.motor_time_constant
    return np.concatenate((velocity, accel, quat_dot, omega_dot, rotor_dot))
