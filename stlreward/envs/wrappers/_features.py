"""What each observation wrapper appends, computed once for the single and the vector wrappers.

A feature reads the float64 state, goal and Euler angles that the quadrotor envs put in ``info``
(never the float32 observation, whose rounding would change the values), laid out one row per
component as in :mod:`stlreward.envs._dynamics` (:class:`Rows`). They are C-contiguous copies,
so that every NumPy call sees the layout the env's own computations see and gives the same bits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal, NamedTuple

import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from stlreward.envs._checks import positive_number
from stlreward.envs._dynamics import (
    POSITION,
    ROTOR_SPEED,
    STATE_DIM,
    VELOCITY,
    QuadrotorParams,
    row_norm,
)
from stlreward.envs.quadrotor_v0 import DT, QuadrotorEnv, QuadrotorVectorEnv
from stlreward.errors import EnvError

Frame = Literal["world", "heading"]
FloatArray = NDArray[np.float64]
_BIG = float(np.finfo(np.float32).max)


class Rows(NamedTuple):
    """What the features read of N quadrotors, one row per component."""

    state: FloatArray
    """the simulator state, shape ``(17, N)``"""
    goal: FloatArray
    """the goals, shape ``(3, N)`` [m]"""
    euler: FloatArray
    """roll, pitch and yaw, shape ``(3, N)`` [rad], as the env computed them"""

    def where(self, mask: NDArray[np.bool_], other: Rows) -> Rows:
        """These rows, with ``other``'s for the quadrotors in ``mask``."""
        return Rows(*(np.where(mask, b, a) for a, b in zip(self, other, strict=True)))


def rows(info: Mapping[str, Any]) -> Rows:
    """``info``'s ``state``, ``goal`` and ``euler`` (one env's or a batch's) as :class:`Rows`."""
    arrays = (
        np.asarray(info[key], dtype=np.float64).reshape(-1, size)
        for key, size in (("state", STATE_DIM), ("goal", 3), ("euler", 3))
    )
    return Rows(*(np.ascontiguousarray(array.T) for array in arrays))


def observation_layout(env: Any) -> Mapping[str, slice]:
    """The ``observation_layout`` of ``env`` or of the nearest env it wraps that has one.

    Raises:
        EnvError: no env in the chain names its observation's layout.
    """
    inner = env
    while not hasattr(inner, "observation_layout"):
        if not hasattr(inner, "env"):
            raise EnvError(
                f"{env!r} wraps no env with an observation_layout: the quadrotor wrappers need "
                "a QuadrotorEnv or QuadrotorVectorEnv underneath"
            )
        inner = inner.env
    layout: Mapping[str, slice] = inner.observation_layout
    return layout


def quadrotor_under(env: Any, wrapper: str) -> QuadrotorEnv | QuadrotorVectorEnv:
    """The quadrotor env at the bottom of ``env``'s wrappers.

    Raises:
        EnvError: ``env`` wraps no :class:`~stlreward.envs.QuadrotorEnv` or
            :class:`~stlreward.envs.QuadrotorVectorEnv`, naming ``wrapper``.
    """
    inner = getattr(env, "unwrapped", None)
    if not isinstance(inner, QuadrotorEnv | QuadrotorVectorEnv):
        raise EnvError(
            f"{wrapper} needs a QuadrotorEnv or QuadrotorVectorEnv underneath (it reads the "
            f"quadrotor's state), got {env!r}"
        )
    return inner


def same_step_autoreset(env: Any) -> bool:
    """Whether the vector env ``env`` autoresets in an episode's last step (``SAME_STEP``)
    rather than in the step after it (``NEXT_STEP``).

    Raises:
        EnvError: for another autoreset mode: the vector wrappers support those two.
    """
    mode = env.metadata.get("autoreset_mode")
    if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        raise EnvError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode!r}")
    return bool(mode == AutoresetMode.SAME_STEP)


def reset_mask(options: Mapping[str, Any] | None, num_envs: int) -> NDArray[np.bool_]:
    """The sub-envs a vector env's ``reset(options=options)`` resets: those of
    ``options["reset_mask"]``, or all."""
    if options is not None and "reset_mask" in options:
        return np.asarray(options["reset_mask"], dtype=np.bool_)
    return np.ones(num_envs, dtype=np.bool_)


def check_frame(frame: Any, wrapper: str) -> Frame:
    """``frame`` if it is ``"world"`` or ``"heading"``.

    Raises:
        EnvError: otherwise, naming ``wrapper``.
    """
    if not isinstance(frame, str) or frame not in ("world", "heading"):
        raise EnvError(f"{wrapper}: frame must be 'world' or 'heading', got {frame!r}")
    return frame  # type: ignore[return-value]


def to_heading(vectors: FloatArray, heading: FloatArray) -> FloatArray:
    """World-frame vectors (shape ``(3, N)``) in each quadrotor's heading frame: turned about z
    by minus its yaw ``heading``, so that x points where the quadrotor's nose does, seen from
    above."""
    cos, sin = np.cos(heading), np.sin(heading)
    x, y = vectors[0], vectors[1]
    return np.stack([cos * x + sin * y, cos * y - sin * x, vectors[2]])


def in_frame(vectors: FloatArray, now: Rows, frame: Frame) -> FloatArray:
    """``vectors`` in ``frame``, for the quadrotors of ``now``."""
    return to_heading(vectors, now.euler[2]) if frame == "heading" else vectors


class Feature:
    """Values appended to each observation: ``size`` of them under ``name`` in the layout.

    Stateless features compute from the state alone; a stateful one keeps per-env state that
    :meth:`bind` sizes, :meth:`start` clears for new episodes and :meth:`advance` updates with
    the state each step reached.
    """

    name: str
    wrapper: str
    """the wrappers' name (single and vector alike), for the errors of the arguments"""
    low: NDArray[np.float32]
    high: NDArray[np.float32]

    def values(self, now: Rows) -> FloatArray:
        """The feature of each quadrotor, shape ``(size, N)``."""
        raise NotImplementedError

    def bind(self, num_envs: int) -> None:
        """Make room for ``num_envs`` envs' state (stateless: nothing)."""

    def start(self, mask: NDArray[np.bool_]) -> None:
        """Clear the state of the envs in ``mask``, which begin an episode."""

    def advance(self, now: Rows) -> None:
        """Update the state with the one every env reached."""


def _bounds(low: float, high: float, size: int) -> tuple[NDArray[np.float32], ...]:
    return np.full(size, low, dtype=np.float32), np.full(size, high, dtype=np.float32)


class GoalRelative(Feature):
    """``g − x`` [m] in ``frame``."""

    name, wrapper = "goal_relative", "GoalRelativeObservation"

    def __init__(self, frame: str) -> None:
        self.frame = check_frame(frame, self.wrapper)
        self.low, self.high = _bounds(-_BIG, _BIG, 3)

    def values(self, now: Rows) -> FloatArray:
        return in_frame(now.goal - now.state[POSITION], now, self.frame)


class RotorSpeed(Feature):
    """The four rotor speeds as ``Ω / Ω_hover − 1``."""

    name, wrapper = "rotor_speed", "RotorSpeedObservation"

    def __init__(self, params: QuadrotorParams) -> None:
        self.hover = params.hover_rotor_speed
        self.low, self.high = _bounds(-1.0, params.max_rotor_speed / self.hover - 1.0, 4)

    def values(self, now: Rows) -> FloatArray:
        result: FloatArray = now.state[ROTOR_SPEED] / self.hover - 1.0
        return result


class HeadingVelocity(Feature):
    """The velocity [m/s] in the heading frame."""

    name, wrapper = "heading_velocity", "HeadingVelocityObservation"

    def __init__(self) -> None:
        self.low, self.high = _bounds(-_BIG, _BIG, 3)

    def values(self, now: Rows) -> FloatArray:
        return to_heading(now.state[VELOCITY], now.euler[2])


class NearGoalError(Feature):
    """``(g − x) / radius`` in ``frame``, each axis clipped to [-1, 1]."""

    name, wrapper = "near_goal_error", "NearGoalErrorObservation"

    def __init__(self, radius: float, frame: str) -> None:
        self.radius = positive_number(f"{self.wrapper}: radius", radius)
        self.frame = check_frame(frame, self.wrapper)
        self.low, self.high = _bounds(-1.0, 1.0, 3)

    def values(self, now: Rows) -> FloatArray:
        relative = in_frame(now.goal - now.state[POSITION], now, self.frame)
        result: FloatArray = np.clip(relative / self.radius, -1.0, 1.0)
        return result


class ErrorIntegral(Feature):
    """The integral of ``g − x`` over the episode's steps within ``radius`` of the goal [m s],
    each world axis clipped to ± ``radius`` · 1 s, shown in ``frame``."""

    name, wrapper = "error_integral", "ErrorIntegralObservation"

    def __init__(self, radius: float, frame: str) -> None:
        self.radius = positive_number(f"{self.wrapper}: radius", radius)
        self.frame = check_frame(frame, self.wrapper)
        # turned into the heading frame, a horizontal pair clipped to ±r has length up to r √2
        bound = self.radius * (math.sqrt(2.0) if self.frame == "heading" else 1.0)
        self.low, self.high = _bounds(-bound, bound, 3)
        self.integral = np.zeros((3, 1))

    def bind(self, num_envs: int) -> None:
        self.integral = np.zeros((3, num_envs))

    def start(self, mask: NDArray[np.bool_]) -> None:
        self.integral[:, mask] = 0.0

    def advance(self, now: Rows) -> None:
        position, goal = now.state[POSITION], now.goal
        near = row_norm(position - goal) < self.radius
        integral = self.integral + (goal - position) * (DT * near)
        self.integral = np.clip(integral, -self.radius, self.radius)

    def values(self, now: Rows) -> FloatArray:
        return in_frame(self.integral, now, self.frame)


def outside_region(
    state: FloatArray, distance: FloatArray, max_distance: float, max_speed: float
) -> NDArray[np.bool_]:
    """Which quadrotors are farther than ``max_distance`` from their goal (``distance``, shape
    ``(N,)``) or faster than ``max_speed``, shape ``(N,)``."""
    outside: NDArray[np.bool_] = (distance > max_distance) | (row_norm(state[VELOCITY]) > max_speed)
    return outside
