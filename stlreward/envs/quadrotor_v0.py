"""Quadrotor position control (the paper's Sec. V-B): ``stlreward/Quadrotor-v0``.

Two front ends share one batched simulator (the task in :mod:`stlreward.envs._quadrotor_batch`,
the physics in :mod:`stlreward.envs._dynamics`): :class:`QuadrotorEnv`, a ``gymnasium.Env``, is
the N = 1 case, and :class:`QuadrotorVectorEnv`, a ``gymnasium.vector.VectorEnv``, steps N
quadrotors with one set of NumPy calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from stlreward.envs._checks import finite_array, flag, goal_box, positive_integer
from stlreward.envs._dynamics import CRAZYFLIE_2, QuadrotorParams
from stlreward.envs._quadrotor_batch import (
    DEFAULT_GOAL_HIGH,
    DEFAULT_GOAL_LOW,
    DEFAULT_MAX_EPISODE_STEPS,
    DT,
    OBS_DIM,
    OBSERVATION_LAYOUT,
    QuadrotorBatch,
    action_for_rotor_speed,
    airframe,
    single_spaces,
    worst_step_reward,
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

VectorStep = tuple[
    NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]
]
"""What :meth:`QuadrotorVectorEnv.step` returns: observations, rewards, terminated, truncated,
info."""

_QuadrotorBatch = QuadrotorBatch
"""The name under which pickled envs (the quadrotor study's checkpoints) find their simulator."""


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
        low, high = goal_box(goal_low, goal_high)
        params = airframe(params)
        self.render_mode = render_mode
        self.observation_space, self.action_space = single_spaces(low, high, params)
        self._batch = QuadrotorBatch(1, params, terminate, low, high)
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
        command = finite_array("action", action, (4,))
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
        speeds = finite_array("rotor_speeds", rotor_speeds, (4,))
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
        low, high = goal_box(goal_low, goal_high)
        params = airframe(params)

        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_observation_space, self.single_action_space = single_spaces(low, high, params)
        self.observation_layout = dict(OBSERVATION_LAYOUT)  # a dict pickles; a mappingproxy not
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)

        self._batch = QuadrotorBatch(num_envs, params, terminate, low, high)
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

    def step(self, actions: NDArray[np.float32]) -> VectorStep:
        """Apply one motor command per sub-env for 5 ms, autoresetting finished sub-envs."""
        self._batch.check_reset()
        commands = finite_array("actions", actions, (self.num_envs, 4))
        return self._step(self._batch.rotor_command(commands))

    def step_rotor_speeds(self, rotor_speeds: NDArray[Any]) -> VectorStep:
        """:meth:`step` with commanded rotor speeds (shape ``(N, 4)`` [rad/s], clipped to
        ``[0, max_rotor_speed]``) in place of actions, as :meth:`QuadrotorEnv.step_rotor_speeds`.
        """
        self._batch.check_reset()
        speeds = finite_array("rotor_speeds", rotor_speeds, (self.num_envs, 4))
        return self._step(self._batch.clipped_speeds(speeds))

    def _step(self, command: NDArray[np.float64]) -> VectorStep:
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
