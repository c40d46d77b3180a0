"""The quadrotor task of the paper's Sec. V-B for N quadrotors at once: its constants, spaces,
start and goal draws, reward (6), observations and info (:class:`QuadrotorBatch`).

:mod:`stlreward.envs.quadrotor_v0` builds both env classes on it (and re-exports the public
names), and :mod:`stlreward.envs._dynamics` holds the physics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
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
    apply_ground_contact,
    quaternion_to_euler,
    rk4_step,
    row_norm,
)
from stlreward.errors import EnvError

__all__ = [
    "DEFAULT_GOAL_HIGH",
    "DEFAULT_GOAL_LOW",
    "DEFAULT_MAX_EPISODE_STEPS",
    "DT",
    "OBSERVATION_LAYOUT",
    "OBS_DIM",
    "QuadrotorBatch",
    "action_for_rotor_speed",
    "airframe",
    "single_spaces",
    "worst_step_reward",
]

DT = 0.005
"""Control period [s]: 200 Hz, one RK4 step per control step."""
OBS_DIM = 16
OBSERVATION_LAYOUT: Mapping[str, slice] = MappingProxyType(
    {
        "position": slice(0, 3),
        "euler": slice(3, 6),
        "velocity": slice(6, 9),
        "body_rate": slice(9, 12),
        "goal": slice(12, 15),
        "collision": slice(15, 16),
    }
)
"""Where each quantity sits in the paper's 16 observation values (the table under "Observation
Space"). The observation wrappers of :mod:`stlreward.envs.wrappers` append after these and
extend the map: ``env.observation_layout`` names every slice of a wrapped env's observation."""
DEFAULT_MAX_EPISODE_STEPS = 1000
"""Default time limit: 1000 steps = 5 s, the horizon of the paper's spec (7)."""

DEFAULT_GOAL_LOW = (-1.0, -1.0, 0.5)
DEFAULT_GOAL_HIGH = (1.0, 1.0, 1.5)
_START_POSITION_LOW = (-0.1, -0.1, 0.9)
_START_POSITION_HIGH = (0.1, 0.1, 1.1)
_START_SPREAD = 0.1
"""Half-width of the uniform start ranges of roll, pitch, yaw [rad], of each velocity
component [m/s] and of each body rate [rad/s]."""

# The coefficients of the vanilla reward (6) of the paper (Hwangbo et al. 2017).
_W_POSITION = 4e-3
_W_ATTITUDE = 2e-4
_W_BODY_RATE = 3e-4
_W_VELOCITY = 5e-4


def worst_step_reward(
    max_distance: float, max_speed: float, params: QuadrotorParams = CRAZYFLIE_2
) -> float:
    """The lowest reward (6) of any state within ``max_distance`` of the goal below ``max_speed``.

    Euler angles are at most (pi, pi/2, pi) in size and each body rate at most
    ``params.max_body_rate``, so each term of (6) has a bound there.

    Example:
        >>> round(worst_step_reward(2.0, 5.0), 4)
        -0.0296
    """
    angles = math.sqrt(2 * math.pi**2 + (math.pi / 2) ** 2)
    rates = math.sqrt(3.0) * params.max_body_rate
    return -(
        _W_POSITION * max_distance
        + _W_ATTITUDE * angles
        + _W_BODY_RATE * rates
        + _W_VELOCITY * max_speed
    )


def action_for_rotor_speed(
    rotor_speed: NDArray[Any], params: QuadrotorParams = CRAZYFLIE_2
) -> NDArray[np.float64]:
    """The action that commands ``rotor_speed`` [rad/s] under the env's mapping
    ``(a + 1) / 2 * max_rotor_speed``.

    The inverse of the mapping inside the action box; a speed the box cannot command gives an
    action outside [-1, 1], which the env clips.

    Example:
        >>> float(action_for_rotor_speed(np.array(CRAZYFLIE_2.max_rotor_speed)))
        1.0
    """
    speed = np.asarray(rotor_speed, dtype=np.float64)
    action: NDArray[np.float64] = speed / (0.5 * params.max_rotor_speed) - 1.0
    return action


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    """Quaternion (w, x, y, z) of intrinsic z-y'-x'' angles, the inverse of quaternion_to_euler."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def airframe(params: Any) -> QuadrotorParams:
    """``params`` if it is a :class:`~stlreward.envs.QuadrotorParams`.

    Raises:
        EnvError: otherwise.
    """
    if not isinstance(params, QuadrotorParams):
        raise EnvError(
            f"params must be a QuadrotorParams (stlreward.envs.CRAZYFLIE_2, for one), got "
            f"{params!r}"
        )
    return params


def single_spaces(
    goal_low: NDArray[np.float64], goal_high: NDArray[np.float64], params: QuadrotorParams
) -> tuple[spaces.Box, spaces.Box]:
    """One quadrotor's observation and action spaces, for goals in the box ``goal_low`` ..
    ``goal_high``."""
    # Position and velocity have no physical bound; like CartPole's velocities they get the
    # largest float32 rather than infinity, which Gymnasium's checker flags.
    big = float(np.finfo(np.float32).max)
    rate = params.max_body_rate
    low = np.array(
        [-big] * 3 + [-np.pi, -np.pi / 2, -np.pi] + [-big] * 3 + [-rate] * 3 + list(goal_low) + [0],
        dtype=np.float32,
    )
    high = np.array(
        [big] * 3 + [np.pi, np.pi / 2, np.pi] + [big] * 3 + [rate] * 3 + list(goal_high) + [1],
        dtype=np.float32,
    )
    observation_space = spaces.Box(low, high, dtype=np.float32)
    action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    return observation_space, action_space


class QuadrotorBatch:
    """N quadrotors with their goals: reset sampling, stepping, observations and rewards.

    Both env classes drive this one object, so that the single env is exactly the N = 1 case.
    Arrays are stored row-per-component (see :mod:`stlreward.envs._dynamics`).
    """

    def __init__(
        self,
        num_envs: int,
        params: QuadrotorParams,
        terminate_on_collision: bool,
        goal_low: NDArray[np.float64],
        goal_high: NDArray[np.float64],
    ) -> None:
        self.num_envs = num_envs
        self.params = params
        self.terminate_on_collision = terminate_on_collision
        self.goal_low = goal_low
        self.goal_high = goal_high
        self.state = np.zeros((STATE_DIM, num_envs))
        self.goal = np.zeros((3, num_envs))
        self.euler = np.zeros((3, num_envs))
        self.collision = np.zeros(num_envs, dtype=np.bool_)
        self.is_reset = np.zeros(num_envs, dtype=np.bool_)

    def reset_one(self, index: int, rng: np.random.Generator) -> None:
        """Draw a start state and a goal for quadrotor ``index`` from ``rng``.

        The draws are made one quadrotor at a time, in a fixed order, so that a sub-env of the
        vector env seeded like a single env draws the same numbers.
        """
        position = rng.uniform(_START_POSITION_LOW, _START_POSITION_HIGH)
        roll, pitch, yaw = rng.uniform(-_START_SPREAD, _START_SPREAD, size=3)
        velocity = rng.uniform(-_START_SPREAD, _START_SPREAD, size=3)
        body_rate = rng.uniform(-_START_SPREAD, _START_SPREAD, size=3)
        goal = rng.uniform(self.goal_low, self.goal_high)
        # Stored as the start plus its offset from the start, which can differ from the drawn
        # goal in the last bit: the published results' episodes were drawn this way.
        goal = position + (goal - position)
        column = self.state[:, index]
        column[POSITION] = position
        column[VELOCITY] = velocity
        column[QUATERNION] = euler_to_quaternion(roll, pitch, yaw)
        column[BODY_RATE] = body_rate
        # Start with the rotors at hover speed: a hand launch, not a cold start on the ground.
        column[ROTOR_SPEED] = self.params.hover_rotor_speed
        self.goal[:, index] = goal
        self.euler[:, index] = quaternion_to_euler(self.state[QUATERNION, index : index + 1])[:, 0]
        self.collision[index] = False
        self.is_reset[index] = True

    def step(self, command: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Hold the rotor speed commands ``command`` (shape ``(4, N)`` [rad/s], within
        ``[0, max_rotor_speed]``) for one control period.

        Returns:
            The reward (6) and the termination flag of every quadrotor, shapes ``(N,)``.
        """
        self.state = rk4_step(self.state, command, DT, self.params)
        self.collision = apply_ground_contact(self.state)
        self.euler = quaternion_to_euler(self.state[QUATERNION])
        reward = -(
            _W_POSITION * self.distance_to_goal()
            + _W_ATTITUDE * row_norm(self.euler)
            + _W_BODY_RATE * row_norm(self.state[BODY_RATE])
            + _W_VELOCITY * row_norm(self.state[VELOCITY])
        )
        terminated = self.collision & self.terminate_on_collision
        return reward, terminated

    def rotor_command(self, action: NDArray[np.float64]) -> NDArray[np.float64]:
        """Commanded rotor speeds of actions of shape ``(N, 4)``, shape ``(4, N)`` [rad/s].

        Out-of-range actions are clipped, as the motor driver saturates.
        """
        clipped = np.clip(action.T, -1.0, 1.0)
        return (clipped + 1.0) * (0.5 * self.params.max_rotor_speed)

    def clipped_speeds(self, speeds: NDArray[np.float64]) -> NDArray[np.float64]:
        """Rotor speed commands of shape ``(N, 4)`` clipped to what the motors can run, shape
        ``(4, N)`` [rad/s]."""
        return np.clip(speeds.T, 0.0, self.params.max_rotor_speed)

    def distance_to_goal(self) -> NDArray[np.float64]:
        """Euclidean distance from each quadrotor to its goal, shape ``(N,)`` [m]."""
        return row_norm(self.state[POSITION] - self.goal)

    def observations(self) -> NDArray[np.float32]:
        """The paper's 16 observation values of every quadrotor, shape ``(N, 16)``."""
        obs = np.empty((self.num_envs, OBS_DIM), dtype=np.float32)
        obs[:, OBSERVATION_LAYOUT["position"]] = self.state[POSITION].T
        obs[:, OBSERVATION_LAYOUT["euler"]] = self.euler.T
        obs[:, OBSERVATION_LAYOUT["velocity"]] = self.state[VELOCITY].T
        obs[:, OBSERVATION_LAYOUT["body_rate"]] = self.state[BODY_RATE].T
        obs[:, OBSERVATION_LAYOUT["goal"]] = self.goal.T
        obs[:, OBSERVATION_LAYOUT["collision"]] = self.collision[:, None]
        return obs

    def info(self) -> dict[str, NDArray[Any]]:
        """Diagnostics of every quadrotor, each with a leading axis of length N."""
        return {
            "distance_to_goal": self.distance_to_goal(),
            "rotor_speed": self.state[ROTOR_SPEED].T.copy(),
            "state": self.state.T.copy(),
            "goal": self.goal.T.copy(),
            "euler": self.euler.T.copy(),
        }

    def check_reset(self) -> None:
        """Raise ResetNeeded unless every quadrotor has been reset at least once."""
        if not self.is_reset.all():
            raise ResetNeeded("Cannot call step() before reset(): the quadrotor has no state yet.")
