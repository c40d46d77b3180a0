"""Observation values that accumulate over an episode. A vector version of each, with the same
name, is in :mod:`stlreward.envs.wrappers.vector`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from numpy.typing import NDArray

from stlreward.envs.wrappers import _features as f
from stlreward.envs.wrappers._append import FeatureObservation

__all__ = ["ErrorIntegralObservation"]


class ErrorIntegralObservation(FeatureObservation):
    """Append the time integral of ``g − x`` over the episode's steps within ``radius`` of the
    goal [m s], each world axis clipped to ± ``radius`` · 1 s (3 values, ``"error_integral"``).

    Integrating only near the goal and clipping are the usual guards against wind-up. A policy
    that reads it can cancel a steady offset from the goal as the integral term of a PID
    controller does. The integral restarts at 0 with each episode.

    A vector version of the wrapper exists, with the same name, in
    :mod:`stlreward.envs.wrappers.vector`.

    Args:
        env: a quadrotor env, or a wrapper of one.
        radius: r [m], a positive number.
        frame: ``"world"`` or ``"heading"`` (the integral turned by the current yaw), as in
            :class:`~stlreward.envs.wrappers.GoalRelativeObservation`.

    Raises:
        EnvError: for a radius that is not a positive finite number, or another frame.

    Example:
        >>> from stlreward.envs import QuadrotorEnv
        >>> env = ErrorIntegralObservation(QuadrotorEnv(), radius=0.1)
        >>> obs, info = env.reset(seed=0)
        >>> obs[16:].tolist()
        [0.0, 0.0, 0.0]

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(
        self, env: gym.Env[NDArray[Any], NDArray[Any]], radius: float, frame: str = "world"
    ) -> None:
        super().__init__(env, f.ErrorIntegral(radius, frame))
