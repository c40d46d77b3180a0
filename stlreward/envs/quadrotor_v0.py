"""Quadrotor position control (the paper's Sec. V-B): ``stlreward/Quadrotor-v0``.

Two front ends share one batched simulator (:class:`_QuadrotorBatch`, physics in
:mod:`stlreward.envs._dynamics`): :class:`QuadrotorEnv`, a ``gymnasium.Env``, is the N = 1 case,
and :class:`QuadrotorVectorEnv`, a ``gymnasium.vector.VectorEnv``, steps N quadrotors with one
set of NumPy calls.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from stlreward.envs._checks import flag, point, positive_integer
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
    "QuadrotorEnv",
    "QuadrotorVectorEnv",
    "action_for_rotor_speed",
    "DT",
    "OBS_DIM",
    "OBSERVATION_LAYOUT",
    "DEFAULT_MAX_EPISODE_STEPS",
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


def _goal_box(
    goal_low: Sequence[float], goal_high: Sequence[float]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    low, high = point("goal_low", goal_low), point("goal_high", goal_high)
    if np.any(low > high):
        raise EnvError(f"goal_low {goal_low!r} must not exceed goal_high {goal_high!r}")
    return low, high


def _airframe(params: Any) -> QuadrotorParams:
    if not isinstance(params, QuadrotorParams):
        raise EnvError(
            f"params must be a QuadrotorParams (stlreward.envs.CRAZYFLIE_2, for one), got "
            f"{params!r}"
        )
    return params


def _single_spaces(
    goal_low: NDArray[np.float64], goal_high: NDArray[np.float64], params: QuadrotorParams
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
        column[QUATERNION] = _euler_to_quaternion(roll, pitch, yaw)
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

    ``info`` holds ``distance_to_goal`` [m], ``rotor_speed`` (4 actual rotor speeds, rad/s),
    ``state`` (the 17 values of :attr:`state`), ``goal`` [m] and ``euler`` (roll, pitch, yaw
    [rad]), all float64: the observation wrappers of :mod:`stlreward.envs.wrappers` compute
    from these exact values.

    The learning design of the quadrotor study adds hover-centred actions, a bounded region
    with a terminal reward and more observation values to this task, each a wrapper of
    :mod:`stlreward.envs.wrappers`.

    ## Version History

    * v0: initial version.

    Args:
        terminate_on_collision: end the episode on ground contact.
        goal_low: lower corner of the goal box (x, y, z) [m].
        goal_high: upper corner of the goal box [m].
        params: physical parameters.
        render_mode: only ``None`` is supported.

    Raises:
        EnvError: for a render mode other than ``None``, a ``terminate_on_collision`` that is
            not a bool, a goal box that is not two corners of 3 finite numbers each with
            ``goal_low <= goal_high``, or ``params`` that are not a ``QuadrotorParams``.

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
    ) -> None:
        if render_mode is not None:
            raise EnvError(
                f"QuadrotorEnv does not render; render_mode must be None, got {render_mode!r}"
            )
        terminate = flag("terminate_on_collision", terminate_on_collision)
        low, high = _goal_box(goal_low, goal_high)
        params = _airframe(params)
        self.render_mode = render_mode
        self.observation_space, self.action_space = _single_spaces(low, high, params)
        self._batch = _QuadrotorBatch(1, params, terminate, low, high)
        self.observation_layout = dict(OBSERVATION_LAYOUT)  # a dict pickles; a mappingproxy not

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
        return self._step(self._batch.rotor_command(command[None, :]))

    def step_rotor_speeds(
        self, rotor_speeds: NDArray[Any]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Hold the commanded rotor speeds ``rotor_speeds`` (shape ``(4,)`` [rad/s], clipped
        to ``[0, max_rotor_speed]``) for 5 ms.

        The motors' own interface, below the action mapping: an action wrapper with a mapping
        of its own (:class:`~stlreward.envs.wrappers.HoverCentredAction`) commands through it,
        so that its speeds reach the motors without a round trip through this env's actions.
        """
        self._batch.check_reset()
        speeds = _checked_action(rotor_speeds, (4,), "rotor_speeds")
        return self._step(self._batch.clipped_speeds(speeds[None, :]))

    def _step(
        self, command: NDArray[np.float64]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        reward, terminated = self._batch.step(command)
        obs = self._batch.observations()[0]
        return obs, float(reward[0]), bool(terminated[0]), False, self._info()

    def _info(self) -> dict[str, Any]:
        info = self._batch.info()
        return {
            "distance_to_goal": float(info["distance_to_goal"][0]),
            **{key: info[key][0] for key in ("rotor_speed", "state", "goal", "euler")},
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

    ``options={"reset_mask": mask}`` resets only the sub-envs where ``mask`` (shape ``(N,)``)
    is true, in either mode: how a wrapper that ends episodes itself
    (:class:`~stlreward.envs.wrappers.vector.TerminateOutsideRegion`) restarts them.

    Infos follow Gymnasium's vector convention: ``info["distance_to_goal"]`` has shape ``(N,)``
    and ``info["_distance_to_goal"]`` is its mask; likewise ``rotor_speed`` with shape
    ``(N, 4)``, ``state`` ``(N, 17)``, ``goal`` and ``euler`` ``(N, 3)`` (as in
    :class:`QuadrotorEnv`).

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

    Raises:
        EnvError: for a ``num_envs`` or ``max_episode_steps`` that is not a positive
            integer, an unsupported autoreset or render mode, or a bad
            ``terminate_on_collision``, goal box or ``params`` (as :class:`QuadrotorEnv`).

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
    ) -> None:
        num_envs = positive_integer("num_envs", num_envs)
        max_episode_steps = positive_integer("max_episode_steps", max_episode_steps)
        terminate = flag("terminate_on_collision", terminate_on_collision)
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
        low, high = _goal_box(goal_low, goal_high)
        params = _airframe(params)

        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_observation_space, self.single_action_space = _single_spaces(low, high, params)
        self.observation_layout = dict(OBSERVATION_LAYOUT)  # a dict pickles; a mappingproxy not
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

        self._batch = _QuadrotorBatch(num_envs, params, terminate, low, high)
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
    def np_random_seed(self) -> tuple[int | None, ...]:  # type: ignore[override]
        """The seed of each sub-env's generator, as ``SyncVectorEnv.np_random_seed`` gives."""
        return tuple(self._seeds)

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every sub-env, or those of ``options["reset_mask"]``.

        Args:
            seed: ``None`` (keep each sub-env's generator, or seed it randomly the first time),
                an int ``s`` (sub-env i gets ``s + i``) or one seed per sub-env; with a mask,
                only the masked sub-envs' seeds are used.
            options: ``{"reset_mask": mask}``, a boolean array of shape ``(N,)``: reset only
                the sub-envs where it is true (the others keep their state and step count);
                ``None`` or no mask: all of them.

        Raises:
            EnvError: if a list of seeds does not have one entry per sub-env, or the mask is
                not N booleans.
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
        mask = np.ones(self.num_envs, dtype=np.bool_)
        if options is not None and "reset_mask" in options:
            given = np.asarray(options["reset_mask"])
            if given.dtype != np.bool_ or given.shape != (self.num_envs,):
                raise EnvError(
                    f"options['reset_mask'] must be {self.num_envs} booleans, got "
                    f"{options['reset_mask']!r}"
                )
            mask = given
        for i in np.flatnonzero(mask).tolist():
            single_seed = seeds[i]
            # As gymnasium.Env.reset: a seed (or a first reset) makes a new generator.
            if single_seed is not None or self._rngs[i] is None:
                self._rngs[i], self._seeds[i] = seeding.np_random(single_seed)
            self._batch.reset_one(i, self._rng(i))
        self._elapsed[mask] = 0
        self._autoreset[mask] = False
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
        return self._step(self._batch.rotor_command(commands))

    def step_rotor_speeds(
        self, rotor_speeds: NDArray[Any]
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        """:meth:`step` with commanded rotor speeds (shape ``(N, 4)`` [rad/s], clipped to
        ``[0, max_rotor_speed]``) in place of actions, as :meth:`QuadrotorEnv.step_rotor_speeds`.
        """
        self._batch.check_reset()
        speeds = _checked_action(rotor_speeds, (self.num_envs, 4), "rotor_speeds")
        return self._step(self._batch.clipped_speeds(speeds))

    def _step(
        self, command: NDArray[np.float64]
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        rewards, terminated = self._batch.step(command)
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
