"""Shared helpers of the wrapper tests: a quadrotor env put in a chosen state."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlreward.envs import CRAZYFLIE_2, QuadrotorVectorEnv
from stlreward.envs._dynamics import quaternion_to_euler

HOVER = CRAZYFLIE_2.hover_rotor_speed
SEED = 42


def place(
    envs: Any,
    position: NDArray[Any],
    goal: NDArray[Any],
    quaternion: NDArray[Any] | None = None,
    velocity: NDArray[Any] | None = None,
) -> None:
    """Put the quadrotors of ``envs`` (a reset QuadrotorVectorEnv under wrappers) at rest at
    ``position`` (shape ``(N, 3)``), level unless ``quaternion`` (``(N, 4)``), with rotors at
    hover, goals ``goal``."""
    batch = envs.unwrapped._batch
    assert isinstance(envs.unwrapped, QuadrotorVectorEnv)
    batch.state[:, :] = 0.0
    batch.state[6, :] = 1.0
    if quaternion is not None:
        batch.state[6:10, :] = np.asarray(quaternion).T
    if velocity is not None:
        batch.state[3:6, :] = np.asarray(velocity).T
    batch.state[13:17, :] = HOVER
    batch.state[0:3, :] = np.asarray(position, dtype=np.float64).T
    batch.goal[:, :] = np.asarray(goal, dtype=np.float64).T
    batch.euler = quaternion_to_euler(batch.state[6:10])


def info_of(envs: Any) -> dict[str, Any]:
    """The info the env below would give now (its ``state`` and ``goal``)."""
    info: dict[str, Any] = envs.unwrapped._info()
    return info
