"""Time intervals of the temporal operators, in time units, and their rounding to steps."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import ClassVar

from stlreward.errors import IntervalError
from stlreward.logic.syntax import format_number

__all__ = ["Interval"]


@dataclass(frozen=True, slots=True, repr=False)
class Interval:
    """A time interval ``[lo, hi]`` in time units; ``hi`` may be ``inf``.

    With sampling period ``dt`` the interval covers steps ``round(lo/dt) … round(hi/dt)``:
    ahead of t for the future operators, back from t for the past ones (the rounding rule is
    :meth:`steps`'s).
    """

    lo: float = 0.0
    hi: float = math.inf

    UNBOUNDED: ClassVar[Interval]

    def __post_init__(self) -> None:
        lo, hi = self.lo, self.hi
        if isinstance(lo, bool) or isinstance(hi, bool):
            raise IntervalError(f"interval bounds must be numbers, received [{lo!r}, {hi!r}]")
        if not isinstance(lo, numbers.Real) or not isinstance(hi, numbers.Real):
            raise IntervalError(f"interval bounds must be numbers, received [{lo!r}, {hi!r}]")
        if math.isnan(lo) or math.isnan(hi):
            raise IntervalError(f"interval bounds must not be NaN, received [{lo}, {hi}]")
        if not math.isfinite(lo):
            raise IntervalError(f"an interval must start at a finite time, received [{lo}, {hi}]")
        if lo < 0:
            raise IntervalError(
                f"interval [{lo}, {hi}] starts before 0: bounds are distances from t "
                "(ahead for future operators, back for past ones)"
            )
        if hi < lo:
            raise IntervalError(f"interval [{lo}, {hi}] is reversed: its end is before its start")
        object.__setattr__(self, "lo", float(lo))
        object.__setattr__(self, "hi", float(hi))

    @classmethod
    def of(cls, value: tuple[float, float] | Interval | None) -> Interval:
        """Build from ``(lo, hi)``, an :class:`Interval`, or ``None`` (meaning ``[0, inf)``)."""
        if value is None:
            return cls.UNBOUNDED
        if isinstance(value, Interval):
            return value
        try:
            lo, hi = value
        except (TypeError, ValueError):
            raise IntervalError(f"an interval is a pair (lo, hi), received {value!r}") from None
        return cls(lo, hi)

    @property
    def is_unbounded(self) -> bool:
        """True for ``[0, inf)``, the interval of a bare ``G``/``F``/``U``/``H``/``O``/``S``."""
        return self.lo == 0 and math.isinf(self.hi)

    def steps(self, dt: float) -> tuple[int, int | None]:
        """The interval in steps of ``dt``: ``(lo, hi)`` with ``hi`` None when unbounded.

        The rule: a bound b is ``round(b / dt)`` steps, where ``b / dt`` must be within 10⁻⁶ of
        that whole number, and a bound above 0 is at least one step (so ``[0:2]`` at dt = 10⁹
        is refused, not read as ``[0:0]``). Steps past 2⁵³ (beyond any trace) count as 2⁵³.

        Raises:
            IntervalError: a bound is not a whole number of sampling periods.
        """
        lo = _bound_steps(self.lo, dt)
        hi = None if math.isinf(self.hi) else _bound_steps(self.hi, dt)
        return lo, hi

    def __str__(self) -> str:
        return "" if self.is_unbounded else f"[{format_number(self.lo)}:{format_number(self.hi)}]"

    def __repr__(self) -> str:
        return f"Interval({format_number(self.lo)}, {format_number(self.hi)})"


Interval.UNBOUNDED = Interval()

# Steps beyond any trace: every kernel treats a bound past the trace alike, and 2**53 keeps
# their index arithmetic within int64 (a bound of 1e20 steps would not be).
_MAX_STEPS = 2**53


def _bound_steps(bound: float, dt: float) -> int:
    steps = bound / dt
    if steps > _MAX_STEPS:  # also an overflow to inf (1e20 / 1e-300)
        return _MAX_STEPS
    whole = round(steps)
    if abs(steps - whole) > 1e-6 or (whole == 0 and bound > 0):
        raise IntervalError(
            f"interval bound {bound:g} is not a whole number of sampling periods "
            f"(dt={dt:g} gives {steps:g} steps)"
        )
    return whole
