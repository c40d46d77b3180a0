"""Quadrotor position control (the paper's Sec. V-B): ``stlreward/Quadrotor-v0``.

Two front ends share one batched simulator (:class:`_QuadrotorBatch`, physics in
:mod:`stlreward.envs._dynamics`): :class:`QuadrotorEnv`, a ``gymnasium.Env``, is the N = 1 case,
and :class:`QuadrotorVectorEnv`, a ``gymnasium.vector.VectorEnv``, steps N quadrotors with one
set of NumPy calls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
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
)
from stlreward.errors import EnvError

__all__ = [
    "QuadrotorEnv",
    "QuadrotorVectorEnv",
    "TaskOptions",
    "action_for_rotor_speed",
    "DT",
    "OBS_DIM",
    "EXTENDED_OBS_DIM",
    "DEFAULT_MAX_EPISODE_STEPS",
    "worst_step_reward",
]

DT = 0.005
"""Control period [s]: 200 Hz, one RK4 step per control step."""
OBS_DIM = 16
EXTENDED_OBS_DIM = 23
"""The paper's 16 values, then the goal relative to the position (3) and the rotor speeds (4)."""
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


@dataclass(frozen=True)
class TaskOptions:
    """How the policy commands the motors, when an episode ends, and what it observes.

    The defaults are the literal reading of the paper (Table II): actions span the whole rotor
    speed range, episodes never terminate, the observation is the paper's 16 values. The
    learning design of the case study (``docs/envs/quadrotor.md``, "Learning design") sets
    each field; every field is checked here, once, for both env classes.

    Args:
        action_scale: None, command a in [-1, 1] maps to ``(a + 1) / 2 * max_rotor_speed``; a
            number s in (0, 1], to ``hover_rotor_speed * (1 + s a)`` (still one speed
            command per motor, in a band around hover).
        max_distance: end the episode (terminated) once the quadrotor is farther than this
            from its goal [m]; None, never.
        max_speed: end the episode once the speed exceeds this [m/s]; None, never.
        terminal_reward: the reward of a terminating step, in place of reward (6); None keeps
            reward (6). Set it to at most :func:`worst_step_reward` / (1 - gamma) so that
            ending an episode never pays.
        extended_observation: append the goal relative to the position and the four rotor
            speeds as ``rotor_speed / hover_rotor_speed - 1`` (observation of 23 values).
        near_goal_error: a radius r [m]: append the goal relative to the position divided by
            r, each axis clipped to [-1, 1] (3 more values). The policy's inputs are
            standardised by their running std over training, which is about a metre for
            ``g - x``, so an offset of 5 cm reaches the network as 0.05; this feature gives the
            last r of the approach the whole input range (0.5 at 5 cm for r = 0.1), the high
            gain near the set point a controller would use; None, none.
        error_integral: a radius r [m]: append the time integral of the goal relative to the
            position over the episode's steps within r of the goal [m s], each axis clipped to
            ± r · 1 s (integrating only near the goal and clipping are the usual guards
            against wind-up); None, none. A policy that reads it can cancel a steady offset
            from the goal as the integral term of a PID controller does (3 more values, last).
        heading_frame: express the appended goal-relative values (``g - x``, the near-goal
            error, the error integral) in the heading frame, the world frame turned about z
            by the yaw, and append the velocity in that frame after the rotor speeds (3 more
            values). The dynamics do not depend on the heading, so in this frame the command
            that holds a given offset does not either; in the world frame a policy must learn
            the rotation by its yaw, which drifts. The paper's 16 values stay in the world
            frame. Needs ``extended_observation``.

    Raises:
        EnvError: for a scale outside (0, 1], a non-positive bound, a non-finite reward or
            ``heading_frame`` without ``extended_observation``.
    """

    action_scale: float | None = None
    max_distance: float | None = None
    max_speed: float | None = None
    terminal_reward: float | None = None
    extended_observation: bool = False
    near_goal_error: float | None = None
    error_integral: float | None = None
    heading_frame: bool = False

    def __post_init__(self) -> None:
        scale = self.action_scale
        if scale is not None and not (math.isfinite(scale) and 0 < scale <= 1):
            raise EnvError(f"action_scale must be in (0, 1] or None, got {scale!r}")
        for name in ("max_distance", "max_speed", "near_goal_error", "error_integral"):
            bound = getattr(self, name)
            if bound is not None and not (math.isfinite(bound) and bound > 0):
                raise EnvError(f"{name} must be a positive finite number or None, got {bound!r}")
        if self.terminal_reward is not None and not math.isfinite(self.terminal_reward):
            raise EnvError(f"terminal_reward must be finite or None, got {self.terminal_reward!r}")
        if self.heading_frame and not self.extended_observation:
            raise EnvError("heading_frame needs extended_observation: it turns the values it adds")

    @property
    def obs_dim(self) -> int:
        """Length of the observation vector."""
        base = EXTENDED_OBS_DIM if self.extended_observation else OBS_DIM
        extras = (self.near_goal_error, self.error_integral)
        return base + 3 * (sum(extra is not None for extra in extras) + self.heading_frame)


def _fraction(name: str, value: float, *, zero: bool) -> float:
    """``value`` as a float if it lies in [0, 1] (``zero``) or (0, 1].

    Raises:
        EnvError: it does not, naming ``name``.
    """
    low_ok = value >= 0 if zero else value > 0
    if not (math.isfinite(value) and low_ok and value <= 1):
        interval = "[0, 1]" if zero else "(0, 1]"
        raise EnvError(f"{name} must be in {interval}, got {value!r}")
    return float(value)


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
    rotor_speed: NDArray[Any], task: TaskOptions, params: QuadrotorParams = CRAZYFLIE_2
) -> NDArray[np.float64]:
    """The action that commands ``rotor_speed`` [rad/s] under ``task``'s action mapping.

    The inverse of the env's mapping inside the action box; a speed the box cannot command
    gives an action outside [-1, 1], which the env clips.

    Example:
        >>> speed = CRAZYFLIE_2.hover_rotor_speed
        >>> float(action_for_rotor_speed(np.array(speed), TaskOptions(action_scale=0.3)))
        0.0
    """
    speed = np.asarray(rotor_speed, dtype=np.float64)
    if task.action_scale is None:
        action: NDArray[np.float64] = speed / (0.5 * params.max_rotor_speed) - 1.0
    else:
        action = (speed / params.hover_rotor_speed - 1.0) / task.action_scale
    return action


def _euler_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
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


def _box(values: Sequence[float], name: str) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=np.float64)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise EnvError(f"{name} must be 3 finite numbers (x, y, z), got {values!r}")
    return array


def _single_spaces(
    goal_low: NDArray[np.float64],
    goal_high: NDArray[np.float64],
    params: QuadrotorParams,
    task: TaskOptions,
) -> tuple[spaces.Box, spaces.Box]:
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
    if task.extended_observation:
        top = params.max_rotor_speed / params.hover_rotor_speed - 1.0
        low = np.concatenate([low, [-big] * 3, [-1.0] * 4]).astype(np.float32)
        high = np.concatenate([high, [big] * 3, [top] * 4]).astype(np.float32)
    if task.heading_frame:
        low = np.concatenate([low, [-big] * 3]).astype(np.float32)
        high = np.concatenate([high, [big] * 3]).astype(np.float32)
    if task.near_goal_error is not None:
        low = np.concatenate([low, [-1.0] * 3]).astype(np.float32)
        high = np.concatenate([high, [1.0] * 3]).astype(np.float32)
    if task.error_integral is not None:
        # turned into the heading frame, a horizontal pair clipped to +-r has length up to r sqrt 2
        bound = task.error_integral * (math.sqrt(2.0) if task.heading_frame else 1.0)
        low = np.concatenate([low, [-bound] * 3]).astype(np.float32)
        high = np.concatenate([high, [bound] * 3]).astype(np.float32)
    observation_space = spaces.Box(low, high, dtype=np.float32)
    action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    return observation_space, action_space


class _QuadrotorBatch:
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
        task: TaskOptions,
    ) -> None:
        self.num_envs = num_envs
        self.params = params
        self.task = task
        self.terminate_on_collision = terminate_on_collision
        self.goal_low = goal_low
        self.goal_high = goal_high
        self.state = np.zeros((STATE_DIM, num_envs))
        self.goal = np.zeros((3, num_envs))
        self.error_integral = np.zeros((3, num_envs))  # ∫ (goal − position) dt [m s]
        self.euler = np.zeros((3, num_envs))
        self.collision = np.zeros(num_envs, dtype=np.bool_)
        self.is_reset = np.zeros(num_envs, dtype=np.bool_)
        self.goal_scale = 1.0
        self.near_goal_share = 0.0
        self.near_goal_scale = 0.05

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
        # A curriculum brings the goal nearer the start; the draws stay the same, so a seed
        # gives the same episodes at every scale, each a shrunken copy of its full-scale one.
        scale = self.goal_scale
        # Near-goal episodes: one more draw (only when they are on, so that other runs keep
        # their numbers) picks the episodes whose goal is a small copy of its offset.
        if self.near_goal_share > 0 and rng.uniform() < self.near_goal_share:
            scale *= self.near_goal_scale
        goal = position + scale * (goal - position)
        column = self.state[:, index]
        column[POSITION] = position
        column[VELOCITY] = velocity
        column[QUATERNION] = _euler_to_quaternion(roll, pitch, yaw)
        column[BODY_RATE] = body_rate
        # Start with the rotors at hover speed: a hand launch, not a cold start on the ground.
        column[ROTOR_SPEED] = self.params.hover_rotor_speed
        self.goal[:, index] = goal
        self.error_integral[:, index] = 0.0
        self.euler[:, index] = quaternion_to_euler(self.state[QUATERNION, index : index + 1])[:, 0]
        self.collision[index] = False
        self.is_reset[index] = True

    def step(self, action: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Apply ``action`` (shape ``(N, 4)``) for one control period.

        Returns:
            The reward (6) and the termination flag of every quadrotor, shapes ``(N,)``.
        """
        command = self.rotor_command(action)
        self.state = rk4_step(self.state, command, DT, self.params)
        self.collision = apply_ground_contact(self.state)
        self.euler = quaternion_to_euler(self.state[QUATERNION])
        distance = self.distance_to_goal()
        radius = self.task.error_integral
        if radius is not None:
            near = distance < radius
            integral = self.error_integral + (self.goal - self.state[POSITION]) * (DT * near)
            self.error_integral = np.clip(integral, -radius, radius)
        speed = _norm(self.state[VELOCITY])
        reward = -(
            _W_POSITION * distance
            + _W_ATTITUDE * _norm(self.euler)
            + _W_BODY_RATE * _norm(self.state[BODY_RATE])
            + _W_VELOCITY * speed
        )
        terminated = self.collision & self.terminate_on_collision
        task = self.task
        if task.max_distance is not None:
            terminated |= distance > task.max_distance
        if task.max_speed is not None:
            terminated |= speed > task.max_speed
        if task.terminal_reward is not None:
            reward[terminated] = task.terminal_reward
        return reward, terminated

    def rotor_command(self, action: NDArray[np.float64]) -> NDArray[np.float64]:
        """Commanded rotor speeds of actions of shape ``(N, 4)``, shape ``(4, N)`` [rad/s].

        Out-of-range actions are clipped, as the motor driver saturates.
        """
        clipped = np.clip(action.T, -1.0, 1.0)
        scale = self.task.action_scale
        if scale is None:
            return (clipped + 1.0) * (0.5 * self.params.max_rotor_speed)
        return self.params.hover_rotor_speed * (1.0 + scale * clipped)

    def distance_to_goal(self) -> NDArray[np.float64]:
        """Euclidean distance from each quadrotor to its goal, shape ``(N,)`` [m]."""
        return _norm(self.state[POSITION] - self.goal)

    def observations(self) -> NDArray[np.float32]:
        """The observation of every quadrotor, shape ``(N, task.obs_dim)``: the paper's 16
        values, then the extended ones, the near-goal error and the error integral if the
        task has them."""
        obs = np.empty((self.num_envs, self.task.obs_dim), dtype=np.float32)
        obs[:, 0:3] = self.state[POSITION].T
        obs[:, 3:6] = self.euler.T
        obs[:, 6:9] = self.state[VELOCITY].T
        obs[:, 9:12] = self.state[BODY_RATE].T
        obs[:, 12:15] = self.goal.T
        obs[:, 15] = self.collision
        relative, integral = self.goal - self.state[POSITION], self.error_integral
        if self.task.heading_frame:
            yaw = self.euler[2]
            relative, integral = _to_heading(relative, yaw), _to_heading(integral, yaw)
        if self.task.extended_observation:
            obs[:, 16:19] = relative.T
            obs[:, 19:23] = (self.state[ROTOR_SPEED] / self.params.hover_rotor_speed - 1.0).T
        column = EXTENDED_OBS_DIM if self.task.extended_observation else OBS_DIM
        if self.task.heading_frame:
            obs[:, column : column + 3] = _to_heading(self.state[VELOCITY], self.euler[2]).T
            column += 3
        radius = self.task.near_goal_error
        if radius is not None:
            obs[:, column : column + 3] = np.clip(relative / radius, -1.0, 1.0).T
            column += 3
        if self.task.error_integral is not None:
            obs[:, column : column + 3] = integral.T
        return obs

    def info(self) -> dict[str, NDArray[Any]]:
        """Diagnostics of every quadrotor, each with a leading axis of length N."""
        return {
            "distance_to_goal": self.distance_to_goal(),
            "rotor_speed": self.state[ROTOR_SPEED].T.copy(),
        }

    def check_reset(self) -> None:
        """Raise ResetNeeded unless every quadrotor has been reset at least once."""
        if not self.is_reset.all():
            raise ResetNeeded("Cannot call step() before reset(): the quadrotor has no state yet.")


def _to_heading(vectors: NDArray[np.float64], yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    """World-frame vectors (shape ``(3, N)``) in each quadrotor's heading frame: turned about z
    by minus its yaw, so that x points where the quadrotor's nose does, seen from above."""
    cos, sin = np.cos(yaw), np.sin(yaw)
    x, y = vectors[0], vectors[1]
    return np.stack([cos * x + sin * y, cos * y - sin * x, vectors[2]])


def _norm(rows: NDArray[np.float64]) -> NDArray[np.float64]:
    """Euclidean norm over the first axis; written out so that it does not depend on N."""
    result: NDArray[np.float64] = np.sqrt(np.sum(rows * rows, axis=0))
    return result


class QuadrotorEnv(gym.Env[NDArray[Any], NDArray[Any]]):
    """Fly a Crazyflie 2.x quadrotor to a random goal by commanding its four rotor speeds.

    A vector version exists, :class:`QuadrotorVectorEnv`, which steps N of these with the same
    dynamics code (this class is its N = 1 case).

    ## Description

    The quadrotor position-control task of Sec. V-B of the paper (after Hwangbo et al. 2017,
    "Control of a quadrotor with reinforcement learning"): the policy sends commands straight
    to the four motors, 200 times a second, and must bring the vehicle to a goal point drawn at
    random each episode. The simulator is a rigid body with quaternion attitude, rotor thrust
    and rotor drag torque proportional to rotor speed squared, a first-order motor lag,
    gravity and a ground plane at z = 0; it is integrated with one RK4 step per 5 ms control
    step (see ``stlreward.envs._dynamics`` and ``docs/envs/quadrotor.md``).

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: one command per motor, M1 front right, M2 back right, M3
    back left, M4 front left (Crazyflie firmware order; M1 and M3 spin counter-clockwise seen
    from above). Command a maps linearly to the commanded rotor speed
    ``(a + 1) / 2 * 2618 rad/s``; values outside [-1, 1] are clipped. Hover is at
    a = 0.345 (1760 rad/s).

    ## Observation Space

    ``Box(16,) float32`` (world frame z up, body frame x forward / y left / z up):

    | index | observation                                | unit  |
    |-------|--------------------------------------------|-------|
    | 0-2   | position x, y, z                           | m     |
    | 3-5   | roll, pitch, yaw (intrinsic z-y'-x'')      | rad   |
    | 6-8   | linear velocity, world frame               | m/s   |
    | 9-11  | angular velocity, body frame (p, q, r)     | rad/s |
    | 12-14 | goal position                              | m     |
    | 15    | collision: 1.0 while touching the ground   | -     |

    ## Rewards

    The paper's vanilla reward (6): ``r = -(4e-3 |x - g| + 2e-4 |theta| + 3e-4 |omega| +
    5e-4 |v|)``, with theta the Euler angles, omega the body rates and v the linear velocity.
    It is never positive: -0.004 per step at rest 1 m from the goal.

    ## Starting State

    Position uniform in [-0.1, 0.1] x [-0.1, 0.1] x [0.9, 1.1] m; roll, pitch and yaw each
    uniform in [-0.1, 0.1] rad; each velocity component and body rate uniform in [-0.1, 0.1]
    (m/s, rad/s); rotors spinning at hover speed. The goal is uniform in the box
    ``goal_low`` .. ``goal_high``, by default [-1, 1] x [-1, 1] x [0.5, 1.5] m.

    ## Episode End

    * Truncation: after 1000 steps (5 s) under ``gymnasium.make``, set by
      ``max_episode_steps`` at registration.
    * Termination: on ground contact if ``terminate_on_collision=True``. The default is
      ``False``: the rewards are negative, so an episode that ends on a crash makes crashing
      the cheapest way out (docs/design.md, "Termination and evaluation"). Without termination a
      crashed quadrotor lies on the ground, keeps collecting the distance penalty until the
      time limit, and may take off again.

    ## Arguments

    * ``terminate_on_collision``: end the episode when the quadrotor touches the ground.
    * ``goal_low``, ``goal_high``: corners of the goal sampling box [m].
    * ``params``: the airframe, :data:`stlreward.envs.CRAZYFLIE_2` by default.

    ``info`` holds ``distance_to_goal`` [m] and ``rotor_speed`` (4 actual rotor speeds, rad/s).

    ## Version History

    * v0: initial version.

    Args:
        terminate_on_collision: end the episode on ground contact.
        goal_low: lower corner of the goal box (x, y, z) [m].
        goal_high: upper corner of the goal box [m].
        params: physical parameters.
        render_mode: only ``None`` is supported.
        task: action mapping, termination bounds, terminal reward and observation
            (:class:`TaskOptions`; the default is the paper's literal task).

    Raises:
        EnvError: for a render mode other than ``None`` or a malformed goal box.

    Example:
        >>> import gymnasium
        >>> import stlreward.envs
        >>> env = gymnasium.make("stlreward/Quadrotor-v0")
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape, obs.dtype.name
        ((16,), 'float32')
        >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> reward < 0.0, round(float(info["distance_to_goal"]), 3) > 0.0
        (True, True)

    Change logs:
        v0.1.0 - Initially added.
    """

    metadata: dict[str, Any] = {"render_modes": [], "render_fps": round(1.0 / DT)}

    def __init__(
        self,
        terminate_on_collision: bool = False,
        goal_low: Sequence[float] = DEFAULT_GOAL_LOW,
        goal_high: Sequence[float] = DEFAULT_GOAL_HIGH,
        params: QuadrotorParams = CRAZYFLIE_2,
        render_mode: str | None = None,
        task: TaskOptions = TaskOptions(),
    ) -> None:
        if render_mode is not None:
            raise EnvError(
                f"QuadrotorEnv does not render; render_mode must be None, got {render_mode!r}"
            )
        low, high = _box(goal_low, "goal_low"), _box(goal_high, "goal_high")
        if np.any(low > high):
            raise EnvError(f"goal_low {goal_low!r} must not exceed goal_high {goal_high!r}")
        self.render_mode = render_mode
        self.observation_space, self.action_space = _single_spaces(low, high, params, task)
        self._batch = _QuadrotorBatch(1, params, terminate_on_collision, low, high, task)

    @property
    def params(self) -> QuadrotorParams:
        """The airframe's physical parameters."""
        return self._batch.params

    @property
    def state(self) -> NDArray[np.float64]:
        """A copy of the full simulator state, shape ``(17,)``: position, velocity, quaternion
        (w, x, y, z), body rates, rotor speeds (layout in ``stlreward.envs._dynamics``)."""
        return self._batch.state[:, 0].copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode: a new start state and goal drawn from ``self.np_random``."""
        super().reset(seed=seed)
        self._batch.reset_one(0, self.np_random)
        return self._batch.observations()[0], self._info()

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Apply one motor command for 5 ms."""
        self._batch.check_reset()
        command = _checked_action(action, (4,), "action")
        reward, terminated = self._batch.step(command[None, :])
        obs = self._batch.observations()[0]
        return obs, float(reward[0]), bool(terminated[0]), False, self._info()

    def _info(self) -> dict[str, Any]:
        info = self._batch.info()
        return {
            "distance_to_goal": float(info["distance_to_goal"][0]),
            "rotor_speed": info["rotor_speed"][0],
        }


def _checked_action(action: Any, shape: tuple[int, ...], name: str) -> NDArray[np.float64]:
    """The action as float64 of ``shape``; NaN or infinity would silently poison the state."""
    try:
        if np.iscomplexobj(action):  # a cast to float would drop the imaginary part silently
            raise TypeError
        command = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise EnvError(f"{name} must be numbers of shape {shape}, got {action!r}") from None
    if command.shape != shape:
        raise EnvError(f"{name} must have shape {shape}, got shape {command.shape}")
    if not np.isfinite(command).all():
        raise EnvError(f"{name} must be finite, got {command.tolist()}")
    return command


class QuadrotorVectorEnv(VectorEnv[NDArray[Any], NDArray[Any], NDArray[Any]]):
    """N quadrotors of :class:`QuadrotorEnv` stepped together by one batched simulator.

    Sub-env i behaves exactly like ``gymnasium.make("stlreward/Quadrotor-v0")`` reset with seed
    ``seed + i`` inside a ``SyncVectorEnv``: each sub-env draws its starts and goals from its own
    generator, and the time limit and autoreset are handled here the way ``TimeLimit`` and
    ``SyncVectorEnv`` handle them. Build it directly or with ``gymnasium.make_vec(
    "stlreward/Quadrotor-v0", num_envs=N, vectorization_mode="vector_entry_point")``.

    Autoreset: ``NEXT_STEP`` (Gymnasium's default) or ``SAME_STEP``, chosen by
    ``autoreset_mode`` and declared in ``self.metadata["autoreset_mode"]``. With ``NEXT_STEP``,
    the step after a sub-env ends resets it, ignores its action and returns reward 0. With
    ``SAME_STEP``, a sub-env that ends is reset within the same step; its last observation is in
    ``info["final_obs"]`` and its last info in ``info["final_info"]`` (masked by
    ``info["_final_obs"]``). ``DISABLED`` and ``options["reset_mask"]`` are not supported.

    Infos follow Gymnasium's vector convention: ``info["distance_to_goal"]`` has shape ``(N,)``
    and ``info["_distance_to_goal"]`` is its mask; likewise ``rotor_speed`` with shape ``(N, 4)``.

    Args:
        num_envs: number of quadrotors N.
        max_episode_steps: time limit per episode in steps (1000 = 5 s).
        terminate_on_collision: end a sub-env's episode on ground contact.
        goal_low: lower corner of the goal box (x, y, z) [m].
        goal_high: upper corner of the goal box [m].
        params: physical parameters.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` or ``AutoresetMode.SAME_STEP`` (or their
            string values).
        render_mode: only ``None`` is supported.
        task: action mapping, termination bounds, terminal reward and observation
            (:class:`TaskOptions`).

    Raises:
        EnvError: for a non-positive ``num_envs`` or ``max_episode_steps``, an unsupported
            autoreset or render mode, or a malformed goal box.

    Example:
        >>> import gymnasium
        >>> import numpy as np
        >>> import stlreward.envs
        >>> envs = gymnasium.make_vec("stlreward/Quadrotor-v0", num_envs=8,
        ...                           vectorization_mode="vector_entry_point")
        >>> obs, info = envs.reset(seed=0)
        >>> obs.shape
        (8, 16)
        >>> obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())
        >>> rewards.shape, bool(np.all(rewards < 0))
        ((8,), True)

    Change logs:
        v0.1.0 - Initially added.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
        terminate_on_collision: bool = False,
        goal_low: Sequence[float] = DEFAULT_GOAL_LOW,
        goal_high: Sequence[float] = DEFAULT_GOAL_HIGH,
        params: QuadrotorParams = CRAZYFLIE_2,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        task: TaskOptions = TaskOptions(),
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise EnvError(f"num_envs must be a positive integer, got {num_envs!r}")
        if (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, int)
            or max_episode_steps < 1
        ):
            raise EnvError(
                f"max_episode_steps must be a positive integer, got {max_episode_steps!r}"
            )
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError as e:
            raise EnvError(
                f"autoreset_mode must be 'NextStep' or 'SameStep', got {autoreset_mode!r}"
            ) from e
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise EnvError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode!r}")
        if render_mode is not None:
            raise EnvError(
                f"QuadrotorVectorEnv does not render; render_mode must be None, got {render_mode!r}"
            )
        low, high = _box(goal_low, "goal_low"), _box(goal_high, "goal_high")
        if np.any(low > high):
            raise EnvError(f"goal_low {goal_low!r} must not exceed goal_high {goal_high!r}")

        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_observation_space, self.single_action_space = _single_spaces(
            low, high, params, task
        )
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

        self._batch = _QuadrotorBatch(num_envs, params, terminate_on_collision, low, high, task)
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._seeds: list[int | None] = [None] * num_envs
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)

    @property
    def params(self) -> QuadrotorParams:
        """The airframe's physical parameters."""
        return self._batch.params

    @property
    def state(self) -> NDArray[np.float64]:
        """A copy of the full simulator state, shape ``(N, 17)`` (layout as in
        :attr:`QuadrotorEnv.state`)."""
        return self._batch.state.T.copy()

    @property
    def goal_scale(self) -> float:
        """Goals of the episodes that start from now on lie at this fraction of their drawn
        offset from the start position (1: the env's goal box; smaller: a curriculum's nearer
        goals). The random draws do not change with it.

        Raises:
            EnvError: set outside (0, 1].
        """
        return self._batch.goal_scale

    @goal_scale.setter
    def goal_scale(self, scale: float) -> None:
        self._batch.goal_scale = _fraction("goal_scale", scale, zero=False)

    @property
    def near_goal_share(self) -> float:
        """The share of the episodes that start from now on whose goal lies at
        :attr:`near_goal_scale` of its offset from the start (0: none): episodes that begin
        beside their goal, of holding still at it, mixed into training.

        Raises:
            EnvError: set outside [0, 1].
        """
        return self._batch.near_goal_share

    @near_goal_share.setter
    def near_goal_share(self, share: float) -> None:
        self._batch.near_goal_share = _fraction("near_goal_share", share, zero=True)

    @property
    def near_goal_scale(self) -> float:
        """The fraction of its drawn offset at which a near-goal episode's goal lies (0.05:
        within 9 cm of the start for the env's goal box).

        Raises:
            EnvError: set outside (0, 1].
        """
        return self._batch.near_goal_scale

    @near_goal_scale.setter
    def near_goal_scale(self, scale: float) -> None:
        self._batch.near_goal_scale = _fraction("near_goal_scale", scale, zero=False)

    @property
    def np_random_seed(self) -> tuple[int | None, ...]:  # type: ignore[override]
        """The seed of each sub-env's generator, as ``SyncVectorEnv.np_random_seed`` gives."""
        return tuple(self._seeds)

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every sub-env.

        Args:
            seed: ``None`` (keep each sub-env's generator, or seed it randomly the first time),
                an int ``s`` (sub-env i gets ``s + i``) or one seed per sub-env.
            options: unused.

        Raises:
            EnvError: if a list of seeds does not have one entry per sub-env.
        """
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise EnvError(
                    f"seed must have one entry per sub-env ({self.num_envs}), got {len(seeds)}"
                )
        for i, single_seed in enumerate(seeds):
            # As gymnasium.Env.reset: a seed (or a first reset) makes a new generator.
            if single_seed is not None or self._rngs[i] is None:
                self._rngs[i], self._seeds[i] = seeding.np_random(single_seed)
            self._batch.reset_one(i, self._rng(i))
        self._elapsed[:] = 0
        self._autoreset[:] = False
        return self._batch.observations(), self._info()

    def step(
        self, actions: NDArray[np.float32]
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        """Apply one motor command per sub-env for 5 ms, autoresetting finished sub-envs."""
        self._batch.check_reset()
        commands = _checked_action(actions, (self.num_envs, 4), "actions")
        rewards, terminated = self._batch.step(commands)
        self._elapsed += 1
        truncated = self._elapsed >= self.max_episode_steps

        if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP:
            # Sub-envs that ended last step were stepped above along with the rest (cheaper than
            # masking the batch); their step is discarded here and replaced by a reset.
            for i in np.flatnonzero(self._autoreset).tolist():
                self._batch.reset_one(i, self._rng(i))
                self._elapsed[i] = 0
            rewards[self._autoreset] = 0.0
            terminated[self._autoreset] = False
            truncated[self._autoreset] = False
            obs = self._batch.observations()
            info = self._info()
            self._autoreset = terminated | truncated
        else:
            done = terminated | truncated
            obs = self._batch.observations()
            info = self._info()
            if done.any():
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in np.flatnonzero(done).tolist():
                    final_obs[i] = obs[i]
                final_info = {**info}
                for key in list(info):
                    if not key.startswith("_"):
                        final_info[f"_{key}"] = done.copy()
                for i in np.flatnonzero(done).tolist():
                    self._batch.reset_one(i, self._rng(i))
                    self._elapsed[i] = 0
                obs = self._batch.observations()
                info = self._info()
                info.update(
                    final_obs=final_obs,
                    _final_obs=done.copy(),
                    final_info=final_info,
                    _final_info=done.copy(),
                )
        return obs, rewards, terminated, truncated, info

    def _rng(self, index: int) -> np.random.Generator:
        rng = self._rngs[index]
        if rng is None:
            raise ResetNeeded("Cannot autoreset a sub-env that was never reset.")
        return rng

    def _info(self) -> dict[str, Any]:
        info: dict[str, Any] = self._batch.info()
        for key in list(info):
            info[f"_{key}"] = np.ones(self.num_envs, dtype=np.bool_)
        return info
