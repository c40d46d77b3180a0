"""Action mappings other than the paper's, onto the quadrotor's rotor speeds. A vector version of
each, with the same name, is in :mod:`stlreward.envs.wrappers.vector`."""

from __future__ import annotations

from typing import Any, TypeVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from stlreward.envs._checks import finite_array, is_number
from stlreward.envs._dynamics import CRAZYFLIE_2, QuadrotorParams
from stlreward.envs.quadrotor_v0 import QuadrotorEnv
from stlreward.errors import EnvError

__all__ = ["HoverCentredAction", "hover_centred_action"]

Q = TypeVar("Q")


def check_scale(scale: Any) -> float:
    """``scale`` as a float if it is a number in (0, 1].

    Raises:
        EnvError: otherwise.
    """
    if not (is_number(scale) and 0 < scale <= 1):  # NaN fails the comparison
        raise EnvError(f"HoverCentredAction: scale must be in (0, 1], got {scale!r}")
    return float(scale)


def hover_centred_arguments(env: Any, scale: Any, quadrotor: type[Q]) -> tuple[Q, float]:
    """``env`` and ``scale`` (as a float) if ``env`` is a ``quadrotor`` itself
    (:class:`QuadrotorEnv` or :class:`~stlreward.envs.QuadrotorVectorEnv`) and ``scale`` a
    number in (0, 1]: the checks of both :class:`HoverCentredAction` wrappers.

    Raises:
        EnvError: otherwise.
    """
    if not isinstance(env, quadrotor):
        raise EnvError(
            f"HoverCentredAction wraps a {quadrotor.__name__} itself, got {env!r}: put the "
            "other wrappers around it"
        )
    return env, check_scale(scale)


def hover_rotor_speeds(
    action: NDArray[np.float64], scale: float, params: QuadrotorParams
) -> NDArray[np.float64]:
    """The rotor speeds [rad/s] that ``action`` commands, ``Ω_hover (1 + scale · a)`` with ``a``
    clipped to [-1, 1] (any shape)."""
    speeds: NDArray[np.float64] = params.hover_rotor_speed * (
        1.0 + scale * np.clip(action, -1.0, 1.0)
    )
    return speeds


def hover_centred_action(
    rotor_speed: NDArray[Any], scale: float, params: QuadrotorParams = CRAZYFLIE_2
) -> NDArray[np.float64]:
    """The action that commands ``rotor_speed`` [rad/s] under :class:`HoverCentredAction`.

    The inverse of its mapping inside the action box; a speed outside the band gives an action
    outside [-1, 1], which the wrapper clips.

    Example:
        >>> float(hover_centred_action(np.array(CRAZYFLIE_2.hover_rotor_speed), 0.3))
        0.0
    """
    speed = np.asarray(rotor_speed, dtype=np.float64)
    action: NDArray[np.float64] = (speed / params.hover_rotor_speed - 1.0) / scale
    return action


class HoverCentredAction(gym.Wrapper[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]):
    """Command each rotor in a band about hover: a in [-1, 1] asks for ``Ω_hover (1 + scale a)``.

    Still one speed command per motor, but a = 0 hovers and a policy's exploration noise is a
    band about hover instead of the whole range (gym-pybullet-drones uses ±5 % of the hover
    speed for the same reason); ±15 % is 0.72–1.32 times the hover thrust, enough to tilt and
    climb. Speeds above what the motors run are clipped to it (``scale`` above 0.487 for the
    Crazyflie).

    It wraps :class:`~stlreward.envs.QuadrotorEnv` itself (add ``TimeLimit`` and the other
    wrappers around it) and commands through its ``step_rotor_speeds``: mapped onto the
    paper's actions and back, a band's speeds would come out a bit off.

    A vector version of the wrapper exists, with the same name, in
    :mod:`stlreward.envs.wrappers.vector`.

    Args:
        env: a :class:`~stlreward.envs.QuadrotorEnv`.
        scale: the band's half-width as a fraction of the hover speed, in (0, 1].

    Raises:
        EnvError: for another env, or a scale outside (0, 1].

    Example:
        >>> import numpy as np
        >>> from stlreward.envs import QuadrotorEnv
        >>> env = HoverCentredAction(QuadrotorEnv(), scale=0.15)
        >>> _ = env.reset(seed=0)
        >>> obs, reward, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
        >>> bool(np.allclose(info["rotor_speed"], env.unwrapped.params.hover_rotor_speed))
        True

    Change logs:
        v0.2.0 - Initially added.
    """

    def __init__(self, env: gym.Env[NDArray[Any], NDArray[Any]], scale: float) -> None:
        self._quadrotor, self.scale = hover_centred_arguments(env, scale, QuadrotorEnv)
        super().__init__(env)

    def step(
        self, action: NDArray[Any]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Command the rotor speeds of ``action`` for 5 ms."""
        command = finite_array("action", action, (4,))
        speeds = hover_rotor_speeds(command, self.scale, self._quadrotor.params)
        return self._quadrotor.step_rotor_speeds(speeds)
