"""Observation values the quadrotor study's learning design appends, computed from the state.

Each wrapper appends its values after the observation it wraps and names them in
``observation_layout``; stack them in the order the layout should have. A vector version of
each, with the same name, is in :mod:`stlreward.envs.wrappers.vector`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from numpy.typing import NDArray

from stlreward.envs.wrappers import _features as f
from stlreward.envs.wrappers._append import FeatureObservation

__all__ = [
    "GoalRelativeObservation",
    "HeadingVelocityObservation",
    "NearGoalErrorObservation",
    "RotorSpeedObservation",
]


class GoalRelativeObservation(FeatureObservation):
    """Append the goal relative to the position, ``g − x`` [m] (3 values, ``"goal_relative"``).

    The dynamics depend on where the goal is only through ``g − x``; a policy that reads it
    need not work it out from the absolute position and goal.

    A vector version of the wrapper exists, with the same name, in
    :mod:`stlreward.envs.wrappers.vector`.

    Args:
        env: a quadrotor env, or a wrapper of one.
        frame: ``"world"``, or ``"heading"``: the world frame turned about z by the yaw. The
            dynamics do not depend on the heading, so in that frame the command that holds a
            given offset does not either.

    Raises:
        EnvError: for another frame.

    Example:
        >>> from stlreward.envs import QuadrotorEnv
        >>> env = GoalRelativeObservation(QuadrotorEnv())
        >>> obs, info = env.reset(seed=0)
        >>> obs.shape, env.observation_layout["goal_relative"]
        ((19,), slice(16, 19, None))

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: gym.Env[NDArray[Any], NDArray[Any]], frame: str = "world") -> None:
        super().__init__(env, f.GoalRelative(frame))


class RotorSpeedObservation(FeatureObservation):
    """Append the four rotor speeds as ``Ω / Ω_hover − 1`` (4 values, ``"rotor_speed"``).

    The rotors lag their commands by 60 ms (12 control steps), so without their speeds the
    observation is not Markov.

    A vector version of the wrapper exists, with the same name, in
    :mod:`stlreward.envs.wrappers.vector`.

    Args:
        env: a quadrotor env, or a wrapper of one.

    Raises:
        EnvError: for an env with no quadrotor env underneath.

    Example:
        >>> from stlreward.envs import QuadrotorEnv
        >>> env = RotorSpeedObservation(QuadrotorEnv())
        >>> obs, info = env.reset(seed=0)
        >>> [round(float(v), 6) for v in obs[16:]]  # the rotors start at hover
        [0.0, 0.0, 0.0, 0.0]

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: gym.Env[NDArray[Any], NDArray[Any]]) -> None:
        quadrotor = f.quadrotor_under(env, f.RotorSpeed.wrapper)
        super().__init__(env, f.RotorSpeed(quadrotor.params))


class HeadingVelocityObservation(FeatureObservation):
    """Append the velocity in the heading frame [m/s] (3 values, ``"heading_velocity"``).

    The heading frame is the world frame turned about z by the yaw; see
    :class:`GoalRelativeObservation`'s ``frame``.

    A vector version of the wrapper exists, with the same name, in
    :mod:`stlreward.envs.wrappers.vector`.

    Args:
        env: a quadrotor env, or a wrapper of one.

    Example:
        >>> from stlreward.envs import QuadrotorEnv
        >>> env = HeadingVelocityObservation(QuadrotorEnv())
        >>> env.observation_space.shape
        (19,)

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: gym.Env[NDArray[Any], NDArray[Any]]) -> None:
        super().__init__(env, f.HeadingVelocity())


class NearGoalErrorObservation(FeatureObservation):
    """Append ``(g − x) / radius``, each axis clipped to [-1, 1] (3 values, ``"near_goal_error"``).

    A policy's inputs are usually standardised by their running std over training, which is
    about a metre for ``g − x``, so an offset of 5 cm reaches the network as 0.05; this feature
    gives the last ``radius`` of the approach the whole input range (0.5 at 5 cm for a radius
    of 0.1 m), the high gain near the set point that a controller would use.

    A vector version of the wrapper exists, with the same name, in
    :mod:`stlreward.envs.wrappers.vector`.

    Args:
        env: a quadrotor env, or a wrapper of one.
        radius: r [m], a positive number.
        frame: ``"world"`` or ``"heading"``, as in :class:`GoalRelativeObservation`.

    Raises:
        EnvError: for a radius that is not a positive finite number, or another frame.

    Example:
        >>> from stlreward.envs import QuadrotorEnv
        >>> env = NearGoalErrorObservation(QuadrotorEnv(), radius=0.1)
        >>> obs, info = env.reset(seed=0)
        >>> bool((abs(obs[16:]) <= 1).all())
        True

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(
        self, env: gym.Env[NDArray[Any], NDArray[Any]], radius: float, frame: str = "world"
    ) -> None:
        super().__init__(env, f.NearGoalError(radius, frame))
