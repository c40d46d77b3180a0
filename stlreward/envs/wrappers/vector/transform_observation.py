"""Vector versions of :mod:`stlreward.envs.wrappers.transform_observation`, same names: one
NumPy pass over all sub-envs per step, both autoreset modes (``info["final_obs"]`` included)."""

from __future__ import annotations

from gymnasium.vector import VectorEnv

from stlreward.envs.wrappers import _features as f
from stlreward.envs.wrappers._append import VectorFeatureObservation

__all__ = [
    "GoalRelativeObservation",
    "HeadingVelocityObservation",
    "NearGoalErrorObservation",
    "RotorSpeedObservation",
]


class GoalRelativeObservation(VectorFeatureObservation):
    """Append ``g − x`` [m] to each sub-env's observation: the vector version of
    :class:`stlreward.envs.wrappers.GoalRelativeObservation` (same arguments).

    Example:
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> envs = GoalRelativeObservation(QuadrotorVectorEnv(3), frame="heading")
        >>> obs, info = envs.reset(seed=0)
        >>> obs.shape
        (3, 19)

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: VectorEnv, frame: str = "world") -> None:
        super().__init__(env, f.GoalRelative(frame))


class RotorSpeedObservation(VectorFeatureObservation):
    """Append ``Ω / Ω_hover − 1`` of the four rotors: the vector version of
    :class:`stlreward.envs.wrappers.RotorSpeedObservation`.

    Example:
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> RotorSpeedObservation(QuadrotorVectorEnv(3)).single_observation_space.shape
        (20,)

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: VectorEnv) -> None:
        quadrotor = f.quadrotor_under(env, f.RotorSpeed.wrapper)
        super().__init__(env, f.RotorSpeed(quadrotor.params))


class HeadingVelocityObservation(VectorFeatureObservation):
    """Append the velocity in the heading frame: the vector version of
    :class:`stlreward.envs.wrappers.HeadingVelocityObservation`.

    Example:
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> HeadingVelocityObservation(QuadrotorVectorEnv(3)).observation_layout["heading_velocity"]
        slice(16, 19, None)

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: VectorEnv) -> None:
        super().__init__(env, f.HeadingVelocity())


class NearGoalErrorObservation(VectorFeatureObservation):
    """Append ``(g − x) / radius`` clipped to [-1, 1]: the vector version of
    :class:`stlreward.envs.wrappers.NearGoalErrorObservation` (same arguments).

    Example:
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> envs = NearGoalErrorObservation(QuadrotorVectorEnv(3), radius=0.1)
        >>> obs, info = envs.reset(seed=0)
        >>> bool((abs(obs[:, 16:]) <= 1).all())
        True

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: VectorEnv, radius: float, frame: str = "world") -> None:
        super().__init__(env, f.NearGoalError(radius, frame))
