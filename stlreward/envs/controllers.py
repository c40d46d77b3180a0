"""A reference controller for ``stlreward/Quadrotor-v0``: what flying well looks like without RL.

:class:`GeometricController` is the cascade a control engineer would write for this airframe: a
position PD loop asks for a force, the force fixes the desired thrust axis, an attitude PD loop on
the rotation error of SO(3) (Lee, Leok & McClamroch, "Geometric tracking control of a quadrotor
UAV on SE(3)", CDC 2010) asks for torques, and the env's own mixer, inverted, turns thrust and
torques into the four rotor speeds. It reads nothing but the observation a policy sees (the
attitude is rebuilt from the Euler angles) and answers with the env's actions, so it runs
wherever a trained policy runs, through the same ``predict`` call.

Example:
    >>> import numpy as np
    >>> from stlreward.envs import QuadrotorVectorEnv
    >>> envs = QuadrotorVectorEnv(4)
    >>> controller = GeometricController()
    >>> obs, _ = envs.reset(seed=0)
    >>> for _ in range(1000):
    ...     action, _ = controller.predict(obs)
    ...     obs, *_ = envs.step(action)
    >>> bool((np.linalg.norm(obs[:, 0:3] - obs[:, 12:15], axis=1) < 0.05).all())
    True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlreward.envs._dynamics import CRAZYFLIE_2, QuadrotorParams
from stlreward.envs.quadrotor_v0 import OBSERVATION_LAYOUT, action_for_rotor_speed
from stlreward.envs.wrappers.transform_action import check_scale, hover_centred_action

__all__ = ["ControllerGains", "GeometricController", "euler_to_rotation"]


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the cascade, as accelerations per unit error (the airframe's mass and inertia
    multiply them), so they read as the squared natural frequency and 2 ζ ω_n of each loop.

    The position loop (ω_n 2 rad/s, ζ 0.9) is kept well below the attitude loop (ω_n 10 rad/s,
    ζ 0.8), which is itself below the motors' bandwidth (1 / 0.06 s, about 17 rad/s), so that
    each inner loop looks instantaneous to the loop around it.
    """

    position: float = 4.0
    """k_p [1/s^2]"""
    velocity: float = 3.6
    """k_v [1/s]"""
    attitude: float = 100.0
    """k_R [1/s^2]"""
    body_rate: float = 16.0
    """k_ω [1/s]"""
    max_tilt_acceleration: float = 6.0
    """the horizontal acceleration asked of the position loop is clipped to this [m/s^2], which
    bounds the tilt (about 31° here) far from the goal"""


def euler_to_rotation(euler: NDArray[Any]) -> NDArray[np.float64]:
    """Rotation matrices (body to world) of intrinsic z-y'-x'' angles, the env's convention.

    Args:
        euler: roll, pitch, yaw, shape ``(N, 3)`` [rad].

    Returns:
        Shape ``(N, 3, 3)``; column k is body axis k in the world frame.
    """
    roll, pitch, yaw = (np.asarray(euler, dtype=np.float64)[:, i] for i in range(3))
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rotation = np.empty((len(roll), 3, 3))
    rotation[:, 0] = np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], axis=1)
    rotation[:, 1] = np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], axis=1)
    rotation[:, 2] = np.stack([-sp, cp * sr, cp * cr], axis=1)
    return rotation


class GeometricController:
    """Cascaded geometric (SE(3)) position controller on the env's observations.

    Args:
        gains: loop gains (default :class:`ControllerGains`).
        params: the airframe (the env's).
        action_scale: the env's action mapping, to map rotor speeds back to actions: None,
            the paper's (``QuadrotorEnv``); a number, that of
            :class:`~stlreward.envs.wrappers.HoverCentredAction` with that scale.
        yaw: the heading to hold [rad].
    """

    def __init__(
        self,
        gains: ControllerGains | None = None,
        params: QuadrotorParams = CRAZYFLIE_2,
        action_scale: float | None = None,
        yaw: float = 0.0,
    ) -> None:
        self.gains = gains or ControllerGains()
        self.action_scale = None if action_scale is None else check_scale(action_scale)
        self.params, self.yaw = params, yaw
        offset, kappa = params.rotor_offset, params.torque_to_thrust
        # Rows: total thrust, roll, pitch and yaw torque of the four rotor thrusts, the mixer of
        # stlreward.envs._dynamics.state_derivative; inverted once.
        mixer = np.array(
            [
                [1.0, 1.0, 1.0, 1.0],
                [-offset, -offset, offset, offset],
                [-offset, offset, offset, -offset],
                [-kappa, kappa, -kappa, kappa],
            ]
        )
        self._unmix = np.linalg.inv(mixer)

    def rotor_speeds(self, obs: NDArray[Any]) -> NDArray[np.float64]:
        """Commanded rotor speeds for observations of shape ``(N, >= 16)``, shape ``(N, 4)``."""
        gains, params = self.gains, self.params
        obs = np.asarray(obs, dtype=np.float64)
        layout = OBSERVATION_LAYOUT
        position, velocity = obs[:, layout["position"]], obs[:, layout["velocity"]]
        rate, goal = obs[:, layout["body_rate"]], obs[:, layout["goal"]]
        rotation = euler_to_rotation(obs[:, layout["euler"]])

        # Position loop: the acceleration asked for, gravity compensated, tilt bounded.
        accel = -gains.position * (position - goal) - gains.velocity * velocity
        horizontal = np.linalg.norm(accel[:, 0:2], axis=1, keepdims=True)
        accel[:, 0:2] *= np.minimum(1.0, gains.max_tilt_acceleration / np.maximum(horizontal, 1e-9))
        force = params.mass * (accel + np.array([0.0, 0.0, params.gravity]))
        thrust = np.einsum("ni,ni->n", force, rotation[:, :, 2])

        # Desired attitude: thrust axis along the force, heading self.yaw.
        b3 = force / np.linalg.norm(force, axis=1, keepdims=True)
        heading = np.array([np.cos(self.yaw), np.sin(self.yaw), 0.0])
        b2 = np.cross(b3, heading)
        b2 /= np.linalg.norm(b2, axis=1, keepdims=True)
        desired = np.stack([np.cross(b2, b3), b2, b3], axis=2)

        # Attitude loop on SO(3): e_R = vee(R_d^T R - R^T R_d) / 2, desired body rate zero.
        error = np.einsum("nji,njk->nik", desired, rotation)
        skew = 0.5 * (error - np.transpose(error, (0, 2, 1)))
        e_rotation = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
        inertia = np.array(params.inertia)
        torque = inertia * (-gains.attitude * e_rotation - gains.body_rate * rate)
        torque += np.cross(rate, inertia * rate)

        wrench = np.concatenate([thrust[:, None], torque], axis=1)
        rotor_thrust = np.clip(wrench @ self._unmix.T, 0.0, None)
        speed: NDArray[np.float64] = np.sqrt(rotor_thrust / params.thrust_coefficient)
        return speed

    def predict(
        self,
        obs: NDArray[Any],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """The env's actions for observations of shape ``(N, >= 16)``, as SB3's ``predict``."""
        speeds = self.rotor_speeds(obs)
        if self.action_scale is None:
            action = action_for_rotor_speed(speeds, self.params)
        else:
            action = hover_centred_action(speeds, self.action_scale, self.params)
        return np.clip(action, -1.0, 1.0).astype(np.float32), None
