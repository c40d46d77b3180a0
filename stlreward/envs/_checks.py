"""Argument checks of the quadrotor envs and their wrappers.

Each raises :class:`~stlreward.errors.EnvError` naming the argument and the value received, so
that a bad option fails where it is given rather than as a NumPy error in a later step. NumPy's
numbers count as numbers; ``bool`` does not, although Python treats it as an ``int``, since a
flag where a number is due is a mistake.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlreward.errors import EnvError


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number (Python's or NumPy's), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def finite_number(name: str, value: Any) -> float:
    """``value`` as a float if it is a finite number.

    Raises:
        EnvError: otherwise, naming ``name``.
    """
    if not (is_number(value) and math.isfinite(value)):
        raise EnvError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def positive_number(name: str, value: Any) -> float:
    """``value`` as a float if it is a positive finite number.

    Raises:
        EnvError: otherwise, naming ``name``.
    """
    if not (is_number(value) and math.isfinite(value) and value > 0):
        raise EnvError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def positive_integer(name: str, value: Any) -> int:
    """``value`` as an int if it is a positive integer (Python's or NumPy's, not a bool).

    Raises:
        EnvError: otherwise, naming ``name``.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral) or value < 1:
        raise EnvError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def flag(name: str, value: Any) -> bool:
    """``value`` as a bool if it is ``True`` or ``False`` (or NumPy's).

    Raises:
        EnvError: otherwise, naming ``name``: a truthy string or number would switch the option
            on without saying so.
    """
    if not isinstance(value, bool | np.bool_):
        raise EnvError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def point(name: str, values: Any) -> NDArray[np.float64]:
    """``values`` as a float64 array of shape ``(3,)`` if it is 3 finite numbers (x, y, z).

    Raises:
        EnvError: otherwise, naming ``name``.
    """
    problem = EnvError(f"{name} must be 3 finite numbers (x, y, z), got {values!r}")
    # a sequence or an array: a set or a dict has no order of x, y, z
    ordered = isinstance(values, Sequence) or (isinstance(values, np.ndarray) and values.ndim == 1)
    if isinstance(values, str | bytes) or not ordered:
        raise problem
    items = list(values)
    if len(items) != 3 or not all(is_number(v) and math.isfinite(v) for v in items):
        raise problem
    return np.array([float(v) for v in items], dtype=np.float64)


def goal_box(goal_low: Any, goal_high: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The goal box's corners as float64 arrays if each is a :func:`point` and ``goal_low``
    does not exceed ``goal_high``.

    Raises:
        EnvError: otherwise.
    """
    low, high = point("goal_low", goal_low), point("goal_high", goal_high)
    if np.any(low > high):
        raise EnvError(f"goal_low {goal_low!r} must not exceed goal_high {goal_high!r}")
    return low, high


def finite_array(name: str, values: Any, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``values`` as float64 of ``shape`` if they are finite real numbers: NaN or infinity in
    an action would silently poison the simulator's state.

    Raises:
        EnvError: otherwise, naming ``name``.
    """
    try:
        if np.iscomplexobj(values):  # a cast to float would drop the imaginary part silently
            raise TypeError
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise EnvError(f"{name} must be numbers of shape {shape}, got {values!r}") from None
    if array.shape != shape:
        raise EnvError(f"{name} must have shape {shape}, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise EnvError(f"{name} must be finite, got {array.tolist()}")
    return array
