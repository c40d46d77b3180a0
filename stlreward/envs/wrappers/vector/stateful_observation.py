"""Vector versions of :mod:`stlreward.envs.wrappers.stateful_observation`, same names."""

from __future__ import annotations

from gymnasium.vector import VectorEnv

from stlreward.envs.wrappers import _features as f
from stlreward.envs.wrappers._append import VectorFeatureObservation

__all__ = ["ErrorIntegralObservation"]


class ErrorIntegralObservation(VectorFeatureObservation):
    """Append each sub-env's integral of ``g − x`` near its goal: the vector version of
    :class:`stlreward.envs.wrappers.ErrorIntegralObservation` (same arguments). A sub-env's
    integral restarts at 0 with each of its episodes, in either autoreset mode.

    Example:
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> envs = ErrorIntegralObservation(QuadrotorVectorEnv(3), radius=0.1)
        >>> obs, info = envs.reset(seed=0)
        >>> obs[:, 16:].tolist()
        [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: VectorEnv, radius: float, frame: str = "world") -> None:
        super().__init__(env, f.ErrorIntegral(radius, frame))
