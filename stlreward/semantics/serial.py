"""The one serialiser of the user's objects: what the package stores, it pickles by value.

SB3 saves replay buffers with the standard pickle, which stores functions by reference only, so
a lambda in a signal map, an algebra built from lambdas (docs/semantics.md's Łukasiewicz), or a
user's shaper defined in a script would make ``save_replay_buffer`` fail half-way through its
file. Every object of the package that holds user code (signal maps, algebras, the recorder's
shaper and normaliser) keeps it, in its pickled state, as :func:`by_value` of it: cloudpickle's
bytes (which store lambdas and closures by value) that load back as the object itself.

Example:
    >>> import pickle
    >>> square = by_value(lambda v: v * v, "a function")
    >>> pickle.loads(pickle.dumps(square))(3)
    9
"""

from __future__ import annotations

import pickle
from typing import Any

from stlreward.errors import SerializationError

__all__ = ["by_value"]

# Built-in values and the package's own types need no by-value copy: the plain pickle stores
# them (and a by-value copy of a big array would cost a second copy of its bytes).
_PLAIN = (type(None), bool, int, float, complex, str, bytes, tuple, frozenset)


def by_value(value: Any, what: str) -> Any:
    """An object that pickles as ``value`` by value (cloudpickle) and loads as ``value``.

    Args:
        value: the user's object (a function, an algebra, a shaper, ...).
        what: what it is, for the error (e.g. "the signal map's function for 'x'").

    Raises:
        SerializationError: ``value`` cannot be pickled even by value (it holds an open file,
            a lock, a generator, ...); the message names ``what`` and the reason.
    """
    if isinstance(value, _PLAIN):
        return value
    try:
        import cloudpickle  # type: ignore[import-untyped]
    except ImportError:  # comes with Stable-Baselines3; without it, the plain pickle's rules
        return value
    try:
        payload = cloudpickle.dumps(value)
    except RecursionError:
        raise SerializationError(
            f"{what} ({type(value).__name__}) cannot be pickled: it nests deeper than "
            "Python's recursion limit"
        ) from None
    except Exception as error:  # pickle raises PicklingError, TypeError, AttributeError, ...
        raise SerializationError(
            f"{what} ({_describe(value)}) cannot be pickled ({type(error).__name__}: {error})"
        ) from None
    return _ByValue(payload)


class _ByValue:
    """cloudpickle's bytes of an object; unpickling gives the object back, not this wrapper."""

    __slots__ = ("payload",)

    def __init__(self, payload: bytes) -> None:
        self.payload = payload

    def __reduce__(self) -> tuple[Any, tuple[bytes]]:
        return pickle.loads, (self.payload,)


def _describe(value: Any) -> str:
    name = getattr(value, "__qualname__", None)
    return f"{type(value).__name__} {name}" if name else type(value).__name__
