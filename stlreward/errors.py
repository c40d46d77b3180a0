"""The package's exceptions: one hierarchy rooted at :class:`STLError`.

Every error a user can provoke with bad input is one of these, with a message that names the
problem and where it is (a column of a formula, a signal, a step). Each also derives from the
built-in exception a caller would expect (``ValueError``, ``ImportError``), so generic handlers
keep working.
"""

from __future__ import annotations

__all__ = [
    "STLError",
    "STLSyntaxError",
    "FormulaError",
    "IntervalError",
    "SignalError",
    "MissingSignalError",
    "SignalShapeError",
    "SignalValueError",
    "SemanticsError",
    "ShapingError",
    "EnvError",
    "UsageError",
    "CallOrderError",
    "SerializationError",
    "DependencyNotInstalled",
]


class STLError(Exception):
    """Base class of every error raised by stlreward."""


class STLSyntaxError(STLError, ValueError):
    """A specification's text does not parse.

    Attributes:
        text: the whole specification.
        column: 1-based column of the offending character.
        reason: what was expected and what was found.
    """

    def __init__(self, reason: str, text: str, column: int) -> None:
        self.reason = reason
        self.text = text
        self.column = column
        caret = " " * (column - 1) + "^"
        super().__init__(f"{reason} (column {column})\n  {text}\n  {caret}")


class FormulaError(STLError, ValueError):
    """A formula is well-formed text but not a valid STL formula (e.g. a vector in a predicate)."""


class IntervalError(FormulaError):
    """A temporal operator's interval is negative, reversed or not a number."""


class SignalError(STLError, ValueError):
    """The signals given for evaluation do not fit the formula."""


class MissingSignalError(SignalError):
    """The formula uses a signal that was not given."""


class SignalShapeError(SignalError):
    """Signals have shapes that do not match each other or their use in the formula."""


class SignalValueError(SignalError):
    """A signal holds a value that cannot be evaluated (NaN, infinity, not a number)."""


class SemanticsError(STLError, ValueError):
    """An unknown semantics name, or an algebra that is not usable."""


class ShapingError(STLError, ValueError):
    """A reward shaper, recorder, learner buffer or SB3 integration was given an invalid option."""


class EnvError(STLError, ValueError):
    """An environment of :mod:`stlreward.envs` was given an invalid option or action.

    Gymnasium's own checks (e.g. ``gymnasium.error.ResetNeeded``) keep their Gymnasium types.
    """


class UsageError(STLError, TypeError):
    """An object of the wrong kind where stlreward needs one with a given interface (a shaper
    without the :class:`~stlreward.shaping.Shaper` members, a model without an STL buffer)."""


class CallOrderError(STLError, RuntimeError):
    """Methods were called out of the order they need (e.g. a rollout buffer's steps added
    without being recorded, because its callback is missing)."""


class SerializationError(STLError, TypeError):
    """An object the package must store (a signal map's function, an algebra, a shaper) cannot
    be pickled even by value; the message names the object and what in it is not picklable."""


class DependencyNotInstalled(STLError, ImportError):
    """An optional dependency is missing; the message names the pip extra that provides it."""
