"""The Python front end: build formulas with functions and operators.

The parser calls these same constructors, so ``parse(text)`` and the Python spelling of a
formula give equal ASTs.

Example:
    >>> import stlreward as sr
    >>> x, y = sr.signals("x y")
    >>> sr.G((x < 0.5) & sr.F(y > 0.1, interval=(0, 10))) == sr.parse(
    ...     "always((x<0.5) and eventually[0:10](y>0.1))")
    True
"""

from __future__ import annotations

from stlreward.errors import FormulaError
from stlreward.logic.ast import (
    Always,
    Eventually,
    Expr,
    Formula,
    Function,
    Interval,
    Signal,
    Until,
    _as_formula,
)

__all__ = ["signal", "signals", "G", "F", "U", "always", "eventually", "until", "norm"]

IntervalLike = tuple[float, float] | Interval | None


def signal(name: str) -> Signal:
    """One named signal: ``theta = signal("theta")``."""
    return Signal(name)


def signals(names: str) -> tuple[Signal, ...]:
    """Several signals from a space- or comma-separated string: ``x, y = signals("x y")``."""
    parts = names.replace(",", " ").split()
    if not parts:
        raise FormulaError(f"no signal names in {names!r}")
    return tuple(Signal(name) for name in parts)


def G(phi: Formula, interval: IntervalLike = None) -> Formula:
    """``always[interval] phi``; no interval means ``[0, inf)``."""
    return Always(_as_formula(phi, "G"), Interval.of(interval))


def F(phi: Formula, interval: IntervalLike = None) -> Formula:
    """``eventually[interval] phi``; no interval means ``[0, inf)``."""
    return Eventually(_as_formula(phi, "F"), Interval.of(interval))


def U(phi: Formula, psi: Formula, interval: IntervalLike = None) -> Formula:
    """``phi until[interval] psi``; no interval means ``[0, inf)``."""
    return Until(_as_formula(phi, "U"), _as_formula(psi, "U"), Interval.of(interval))


always = G
eventually = F
until = U


def norm(vector: Expr) -> Expr:
    """Euclidean norm of a vector expression, e.g. ``norm(pos - goal)``."""
    if not isinstance(vector, Expr):
        raise FormulaError(f"norm() takes a signal expression, received {vector!r}")
    return Function("norm", vector)
