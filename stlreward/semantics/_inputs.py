"""Check and convert the signals given for evaluation, once per call, with precise errors."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from stlreward.errors import MissingSignalError, SignalShapeError, SignalValueError

__all__ = ["as_real", "prepare_signals"]

_FLOAT64 = np.dtype(np.float64)


def prepare_signals(
    signals: Mapping[str, ArrayLike], names: tuple[str, ...], vectors: frozenset[str]
) -> list[Any]:
    """``[shape, *arrays]``: the common ``(*batch, T)`` shape and each named signal as float64.

    Raises:
        MissingSignalError: a name is not in ``signals``.
        SignalShapeError: shapes disagree, or a vector/scalar signal has the wrong rank.
        SignalValueError: a signal is not numeric or holds NaN or infinity (the message names
            the signal and the step).
    """
    try:
        values = [signals[name] for name in names]
    except KeyError:
        raise MissingSignalError(_missing(signals, names)) from None
    except TypeError:
        raise SignalValueError(
            f"signals must be a mapping of names to arrays, received {type(signals).__name__}"
        ) from None
    registers: list[Any] = [None]
    shape: tuple[int, ...] | None = None
    for name, value in zip(names, values, strict=True):
        if type(value) is np.ndarray and value.dtype is _FLOAT64:
            array = value
        else:
            array = as_real(name, value)
        vector = name in vectors
        base = array.shape[:-1] if vector else array.shape
        if not base or not base[-1]:
            _base_shape(name, array, vector)  # raises the precise error
        if shape is None:
            shape = base
        elif base != shape:
            raise SignalShapeError(_shape_mismatch(signals, names, vectors))
        # A sum of squares is finite iff every sample is (or it overflowed, which the exact
        # check clears); BLAS's dot is the cheapest reduction and raises no FP warnings.
        if not math.isfinite(np.vdot(array, array)) and not np.isfinite(array).all():
            raise SignalValueError(_first_nonfinite(name, array, vector))
        registers.append(array)
    registers[0] = shape if shape is not None else _shape_without_signals(signals)
    return registers


def _missing(signals: Mapping[str, ArrayLike], names: tuple[str, ...]) -> str:
    missing = next(name for name in names if name not in signals)
    given = ", ".join(repr(key) for key in signals.keys()) or "none"
    return f"the formula uses signal {missing!r}, which was not given (given: {given})"


def _shape_without_signals(signals: Mapping[str, ArrayLike]) -> tuple[int, ...]:
    """A formula over constants only (``1 < 2``) takes its trace shape from any signal given."""
    for name in signals.keys():
        return _base_shape(str(name), as_real(str(name), signals[name]), vector=False)
    raise SignalShapeError(
        "the formula reads no signal, so its trace length is unknown: give at least one signal"
    )


def as_real(
    name: str, value: ArrayLike, step: object = None
) -> np.ndarray[Any, np.dtype[np.float64]]:
    """Signal ``name``'s samples (those of ``step``, where given) as float64.

    Raises:
        SignalValueError: they are complex (NumPy would drop the imaginary part with only a
            warning), not numbers, or a ragged nesting of lists.
    """
    at = "" if step is None else f" at step {step}"
    try:
        array = np.asarray(value)
        if np.iscomplexobj(array):
            raise SignalValueError(f"signal {name!r} is complex{at}; signals must be real")
        return np.asarray(array, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as error:
        if isinstance(error, SignalValueError):
            raise
        raise SignalValueError(
            f"signal {name!r} is not numeric{at} (an array of numbers; not a ragged nesting of "
            f"lists, text or objects): {error}"
        ) from None


def _base_shape(name: str, array: np.ndarray[Any, Any], vector: bool) -> tuple[int, ...]:
    if vector:
        if array.ndim < 2:
            raise SignalShapeError(
                f"signal {name!r} is used as a vector (norm() or [i]) and needs shape (T, k) or "
                f"(*batch, T, k); received shape {array.shape}"
            )
        base = array.shape[:-1]
    else:
        if array.ndim < 1:
            raise SignalShapeError(
                f"signal {name!r} needs shape (T,) or (*batch, T); received a scalar"
            )
        base = array.shape
    if base[-1] == 0:
        raise SignalShapeError(f"signal {name!r} has no samples (shape {array.shape})")
    return tuple(base)


def _first_nonfinite(name: str, array: np.ndarray[Any, Any], vector: bool) -> str:
    where = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
    time_axis = len(where) - (2 if vector else 1)
    detail = f"at step {where[time_axis]}"
    if time_axis > 0:
        detail += f" of batch item {where[:time_axis]}"
    if vector:
        detail += f", component {where[-1]}"
    return f"signal {name!r} has {array[where]} {detail}"


def _shape_mismatch(
    signals: Mapping[str, ArrayLike], names: tuple[str, ...], vectors: frozenset[str]
) -> str:
    shapes = ", ".join(
        f"{name}: {np.shape(signals[name])}{' (vector)' if name in vectors else ''}"
        for name in names
    )
    return "signals must share one shape (*batch, T) (vectors: (*batch, T, k)); received " + shapes
