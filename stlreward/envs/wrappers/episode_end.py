"""When a quadrotor's episode ends, and what its last step pays. A vector version of each, with
the same name, is in :mod:`stlreward.envs.wrappers.vector`."""

from __future__ import annotations

import math
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from stlreward.envs._checks import finite_number, is_number
from stlreward.envs.wrappers._features import outside_region, quadrotor_under, rows
from stlreward.errors import EnvError

__all__ = ["TerminalReward", "TerminateOutsideRegion"]


def region_bounds(env: Any, max_distance: Any, max_speed: Any) -> tuple[float, float]:
    """The bounds as floats, ``inf`` for None: the checks of both
    :class:`TerminateOutsideRegion` wrappers.

    Raises:
        EnvError: for a bound that is not None or a positive finite number, neither bound
            given, or no quadrotor env under ``env``.
    """
    if max_distance is None and max_speed is None:
        raise EnvError("TerminateOutsideRegion needs max_distance, max_speed or both")
    bounds = []
    for name, bound in (("max_distance", max_distance), ("max_speed", max_speed)):
        if bound is None:
            bounds.append(math.inf)
        elif is_number(bound) and math.isfinite(bound) and bound > 0:
            bounds.append(float(bound))
        else:
            raise EnvError(
                f"TerminateOutsideRegion: {name} must be a positive finite number or None, "
                f"got {bound!r}"
            )
    quadrotor_under(env, "TerminateOutsideRegion")
    return bounds[0], bounds[1]


def check_reward(reward: Any) -> float:
    """``reward`` as a float if it is a finite number.

    Raises:
        EnvError: otherwise.
    """
    return finite_number("TerminalReward: reward", reward)


class TerminateOutsideRegion(gym.Wrapper[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]):
    """End the episode (terminated) once the quadrotor is farther than ``max_distance`` from its
    goal or faster than ``max_speed``.

    A bounded region (gym-pybullet-drones, Learning to Fly: out-of-bounds termination) keeps
    the data near the task and bounds every term of reward (6): inside it, no step's reward (6)
    is below :func:`~stlreward.envs.quadrotor_v0.worst_step_reward`. Episodes that end should
    then pay no better than going on, which :class:`TerminalReward` arranges.

    A vector version of the wrapper exists, with the same name, in
    :mod:`stlreward.envs.wrappers.vector`.

    Args:
        env: a quadrotor env, or a wrapper of one.
        max_distance: the bound on the distance to the goal [m]; None, none.
        max_speed: the bound on the speed [m/s]; None, none.

    Raises:
        EnvError: for a bound that is not a positive finite number, neither bound given, or
            no quadrotor env underneath.

    Example:
        >>> import numpy as np
        >>> from stlreward.envs import QuadrotorEnv
        >>> env = TerminateOutsideRegion(QuadrotorEnv(), max_distance=2.5, max_speed=5.0)
        >>> _ = env.reset(seed=0)
        >>> terminated = False
        >>> while not terminated:  # full throttle: up and away
        ...     obs, reward, terminated, truncated, info = env.step(np.ones(4, dtype=np.float32))
        >>> bool(info["distance_to_goal"] > 2.5 or np.linalg.norm(obs[6:9]) > 5.0)
        True

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(
        self,
        env: gym.Env[NDArray[Any], NDArray[Any]],
        max_distance: float | None = None,
        max_speed: float | None = None,
    ) -> None:
        self.max_distance, self.max_speed = region_bounds(env, max_distance, max_speed)
        super().__init__(env)

    def step(
        self, action: NDArray[Any]
    ) -> tuple[NDArray[Any], SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; terminated also where the reached state is outside the region."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        distance = np.array([info["distance_to_goal"]], dtype=np.float64)
        outside = outside_region(rows(info).state, distance, self.max_distance, self.max_speed)
        return obs, reward, bool(terminated or outside[0]), truncated, info


class TerminalReward(gym.Wrapper[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]):
    """Pay ``reward`` for a step that terminates the episode, in place of the env's reward.

    Where every reward is negative, an episode that can end teaches the agent to end it;
    a terminal reward no better than the worst rewards of the remaining steps takes that
    away. For reward (6) inside :class:`TerminateOutsideRegion`'s bounds that is
    ``worst_step_reward(max_distance, max_speed) / (1 - gamma)``
    (:func:`~stlreward.envs.quadrotor_v0.worst_step_reward`). Truncated steps keep their reward.

    A vector version of the wrapper exists, with the same name, in
    :mod:`stlreward.envs.wrappers.vector`.

    Args:
        env: any env.
        reward: the reward of a terminating step, a finite number.

    Raises:
        EnvError: for a reward that is not finite.

    Example:
        >>> import gymnasium
        >>> env = TerminalReward(gymnasium.make("CartPole-v1"), reward=-100.0)
        >>> _ = env.reset(seed=0)
        >>> terminated = False
        >>> while not terminated:
        ...     obs, reward, terminated, truncated, info = env.step(0)
        >>> reward
        -100.0

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: gym.Env[Any, Any], reward: float) -> None:
        super().__init__(env)
        self.terminal_reward = check_reward(reward)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; a terminating step pays ``reward``."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, self.terminal_reward if terminated else reward, terminated, truncated, info
