"""Vector versions of :mod:`stlreward.envs.wrappers.transform_action`, same names."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import VectorEnv, VectorWrapper
from numpy.typing import NDArray

from stlreward.envs._checks import finite_array
from stlreward.envs.quadrotor_v0 import QuadrotorVectorEnv
from stlreward.envs.wrappers.transform_action import hover_centred_arguments, hover_rotor_speeds

__all__ = ["HoverCentredAction"]


class HoverCentredAction(VectorWrapper):
    """Command each rotor of each sub-env in a band about hover: the vector version of
    :class:`stlreward.envs.wrappers.HoverCentredAction` (same arguments). It wraps a
    :class:`~stlreward.envs.QuadrotorVectorEnv` itself.

    Example:
        >>> import numpy as np
        >>> from stlreward.envs import QuadrotorVectorEnv
        >>> envs = HoverCentredAction(QuadrotorVectorEnv(3), scale=0.15)
        >>> _ = envs.reset(seed=0)
        >>> *_, info = envs.step(np.zeros((3, 4), dtype=np.float32))
        >>> bool(np.allclose(info["rotor_speed"], envs.unwrapped.params.hover_rotor_speed))
        True

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: VectorEnv, scale: float) -> None:
        self._quadrotors, self.scale = hover_centred_arguments(env, scale, QuadrotorVectorEnv)
        super().__init__(env)

    def step(
        self, actions: NDArray[Any]
    ) -> tuple[NDArray[np.float32], NDArray[Any], NDArray[Any], NDArray[Any], dict[str, Any]]:
        """Command the rotor speeds of ``actions`` (shape ``(N, 4)``) for 5 ms."""
        commands = finite_array("actions", actions, (self.num_envs, 4))
        speeds = hover_rotor_speeds(commands, self.scale, self._quadrotors.params)
        return self._quadrotors.step_rotor_speeds(speeds)
