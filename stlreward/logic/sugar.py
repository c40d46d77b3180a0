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
    Fall,
    Formula,
    Function,
    Historically,
    Interval,
    Next,
    Once,
    Previous,
    Rise,
    Signal,
    Since,
    Until,
    _as_formula,
)

__all__ = [
    "signal",
    "signals",
    "G",
    "F",
    "U",
    "always",
    "eventually",
    "until",
    "norm",
    "H",
    "O",
    "S",
    "historically",
    "once",
    "since",
    "next_step",
    "previous",
    "rise",
    "fall",
]
FormulaLike = Formula | Expr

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


# An expression where a formula is due means `e > 0`, as in the parser (rtamt: robustness = e).


def G(phi: FormulaLike, interval: IntervalLike = None) -> Formula:
    """``always[interval] phi``; no interval means ``[0, inf)``."""
    return Always(_as_formula(phi, "G"), Interval.of(interval))


def F(phi: FormulaLike, interval: IntervalLike = None) -> Formula:
    """``eventually[interval] phi``; no interval means ``[0, inf)``."""
    return Eventually(_as_formula(phi, "F"), Interval.of(interval))


def U(phi: FormulaLike, psi: FormulaLike, interval: IntervalLike = None) -> Formula:
    """``phi until[interval] psi``; no interval means ``[0, inf)``."""
    return Until(_as_formula(phi, "U"), _as_formula(psi, "U"), Interval.of(interval))


def H(phi: FormulaLike, interval: IntervalLike = None) -> Formula:
    """``historically[interval] phi``: phi at every step of ``[t-b, t-a]``."""
    return Historically(_as_formula(phi, "H"), Interval.of(interval))


def O(phi: FormulaLike, interval: IntervalLike = None) -> Formula:  # noqa: E743
    """``once[interval] phi``: phi at some step of ``[t-b, t-a]``."""
    return Once(_as_formula(phi, "O"), Interval.of(interval))


def S(phi: FormulaLike, psi: FormulaLike, interval: IntervalLike = None) -> Formula:
    """``phi since[interval] psi``: psi at some τ of ``[t-b, t-a]`` and phi ever since."""
    return Since(_as_formula(phi, "S"), _as_formula(psi, "S"), Interval.of(interval))


def next_step(phi: FormulaLike, strong: bool = False) -> Formula:
    """``next phi`` (``s_next phi`` if strong): phi at t + 1."""
    return Next(_as_formula(phi, "next"), strong)


def previous(phi: FormulaLike, strong: bool = False) -> Formula:
    """``prev phi`` (``s_prev phi`` if strong): phi at t − 1."""
    return Previous(_as_formula(phi, "prev"), strong)


def rise(phi: FormulaLike) -> Formula:
    """``rise(phi)``: phi holds at t and not at t − 1."""
    return Rise(_as_formula(phi, "rise"))


def fall(phi: FormulaLike) -> Formula:
    """``fall(phi)``: phi does not hold at t and did at t − 1."""
    return Fall(_as_formula(phi, "fall"))


always = G
eventually = F
until = U
historically = H
once = O
since = S


def norm(vector: Expr) -> Expr:
    """Euclidean norm of a vector expression, e.g. ``norm(pos - goal)``."""
    if not isinstance(vector, Expr):
        raise FormulaError(f"norm() takes a signal expression, received {vector!r}")
    return Function("norm", vector)
