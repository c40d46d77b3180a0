"""The formula AST: small immutable values with structural equality and hashing.

Two families of nodes:

* :class:`Expr` — arithmetic over signals (``x``, ``pos - goal``, ``norm(v)``, ``abs(theta)``).
  Comparing expressions (``<``, ``<=``, ``>``, ``>=``, :meth:`Expr.eq`) gives a :class:`Predicate`.
* :class:`Formula` — STL: predicates, boolean connectives and the future temporal operators
  ``always`` (G), ``eventually`` (F) and ``until`` (U) with intervals in time units.

``str(node)`` prints text in rtamt's syntax that :func:`stlreward.logic.parse` reads back to an
equal node, so formulas can be saved in configs and used as dict keys or test oracles.

This module knows nothing about evaluation: the semantics live in :mod:`stlreward.semantics`.

Example:
    >>> from stlreward.logic import signals, G, F
    >>> x, y = signals("x y")
    >>> phi = G((x < 0.5) & F(y > 0.1, interval=(0, 10)))
    >>> print(phi)
    always((x < 0.5) and eventually[0:10](y > 0.1))
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import ClassVar, NoReturn

from stlreward.errors import FormulaError, IntervalError

__all__ = [
    "Node",
    "Expr",
    "Signal",
    "Constant",
    "Neg",
    "BinOp",
    "Function",
    "Component",
    "Formula",
    "Predicate",
    "Truth",
    "TRUE",
    "FALSE",
    "Not",
    "And",
    "Or",
    "Implies",
    "Interval",
    "Always",
    "Eventually",
    "Until",
    "as_expr",
    "format_number",
]

ARITHMETIC_OPS = ("+", "-", "*", "/", "pow")
COMPARISON_OPS = ("<", "<=", ">", ">=", "==")
#: Functions of one argument; ``norm`` maps a vector signal to its Euclidean norm.
FUNCTIONS = ("abs", "sqrt", "exp", "norm")


def format_number(value: float) -> str:
    """Print a float so that parsing it gives the same float (``2`` rather than ``2.0``)."""
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


class Node:
    """Base of every AST node; ``repr`` is the parseable text, as in metric-temporal-logic."""

    __slots__ = ()

    def __repr__(self) -> str:
        return str(self)


# ----------------------------------------------------------------------------------------------
# Arithmetic expressions


class Expr(Node):
    """An arithmetic expression over signals; compare it to get a :class:`Predicate`."""

    __slots__ = ()

    # Python's `==` stays structural equality (nodes are values); equality predicates are `eq`.
    def eq(self, other: Expr | float) -> Predicate:
        """The predicate ``self == other`` (robustness ``-|self - other|`` under classical)."""
        return Predicate(self, "==", as_expr(other))

    def __lt__(self, other: Expr | float) -> Predicate:
        return Predicate(self, "<", as_expr(other))

    def __le__(self, other: Expr | float) -> Predicate:
        return Predicate(self, "<=", as_expr(other))

    def __gt__(self, other: Expr | float) -> Predicate:
        return Predicate(self, ">", as_expr(other))

    def __ge__(self, other: Expr | float) -> Predicate:
        return Predicate(self, ">=", as_expr(other))

    def __add__(self, other: Expr | float) -> Expr:
        return BinOp("+", self, as_expr(other))

    def __radd__(self, other: float) -> Expr:
        return BinOp("+", as_expr(other), self)

    def __sub__(self, other: Expr | float) -> Expr:
        return BinOp("-", self, as_expr(other))

    def __rsub__(self, other: float) -> Expr:
        return BinOp("-", as_expr(other), self)

    def __mul__(self, other: Expr | float) -> Expr:
        return BinOp("*", self, as_expr(other))

    def __rmul__(self, other: float) -> Expr:
        return BinOp("*", as_expr(other), self)

    def __truediv__(self, other: Expr | float) -> Expr:
        return BinOp("/", self, as_expr(other))

    def __rtruediv__(self, other: float) -> Expr:
        return BinOp("/", as_expr(other), self)

    def __pow__(self, other: Expr | float) -> Expr:
        return BinOp("pow", self, as_expr(other))

    def __neg__(self) -> Expr:
        return Neg(self)

    def __abs__(self) -> Expr:
        return Function("abs", self)

    def __getitem__(self, index: int) -> Expr:
        return Component(self, index)

    def __bool__(self) -> NoReturn:
        raise TypeError(
            f"the expression {self} has no truth value; compare it (e.g. {self} > 0) to make a "
            "predicate, and parenthesise comparisons: (x < 0.5) & (y > 0.1)"
        )

    def _operand_text(self) -> str:
        """Text of this node as an operand of a binary operator."""
        return str(self)


def as_expr(value: Expr | float) -> Expr:
    """Turn a Python number into a :class:`Constant`; pass expressions through."""
    if isinstance(value, Expr):
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise FormulaError(
            f"expected a signal expression or a number, received {value!r} ({type(value).__name__})"
        )
    return Constant(float(value))


@dataclass(frozen=True, slots=True, repr=False)
class Signal(Expr):
    """A named signal, e.g. ``x`` or ``theta``; a vector signal is used via ``norm`` or ``v[i]``."""

    name: str

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise FormulaError(f"a signal name must be an identifier, received {self.name!r}")

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True, slots=True, repr=False)
class Constant(Expr):
    """A number. Unit suffixes (``2 deg``) are converted to radians when parsed."""

    value: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.value):
            raise FormulaError(f"a constant must be a finite number, received {self.value!r}")

    def __neg__(self) -> Expr:
        # Folding keeps `-0.5` one node whether it is parsed or built in Python.
        return Constant(-self.value)

    def __str__(self) -> str:
        return format_number(self.value)

    def _operand_text(self) -> str:
        return f"({self})" if self.value < 0 else str(self)


@dataclass(frozen=True, slots=True, repr=False)
class Neg(Expr):
    """Arithmetic negation ``-e``."""

    arg: Expr

    def __str__(self) -> str:
        return f"-{self.arg._operand_text()}"

    def _operand_text(self) -> str:
        return f"({self})"


@dataclass(frozen=True, slots=True, repr=False)
class BinOp(Expr):
    """``left op right`` for op in ``+ - * /`` and ``pow``."""

    op: str
    left: Expr
    right: Expr

    def __post_init__(self) -> None:
        if self.op not in ARITHMETIC_OPS:
            raise FormulaError(f"unknown arithmetic operator {self.op!r}")

    def __str__(self) -> str:
        if self.op == "pow":
            return f"pow({self.left}, {self.right})"
        return f"{self.left._operand_text()} {self.op} {self.right._operand_text()}"

    def _operand_text(self) -> str:
        return str(self) if self.op == "pow" else f"({self})"


@dataclass(frozen=True, slots=True, repr=False)
class Function(Expr):
    """``abs(e)``, ``sqrt(e)``, ``exp(e)`` elementwise, or ``norm(v)`` of a vector signal."""

    name: str
    arg: Expr

    def __post_init__(self) -> None:
        if self.name not in FUNCTIONS:
            raise FormulaError(f"unknown function {self.name!r}; known: {', '.join(FUNCTIONS)}")

    def __str__(self) -> str:
        return f"{self.name}({self.arg})"


@dataclass(frozen=True, slots=True, repr=False)
class Component(Expr):
    """Component ``v[i]`` of a vector expression (0-based)."""

    arg: Expr
    index: int

    def __post_init__(self) -> None:
        if isinstance(self.index, bool) or not isinstance(self.index, int) or self.index < 0:
            raise FormulaError(
                f"a component index must be a non-negative integer, received {self.index!r}"
            )

    def __str__(self) -> str:
        return f"{self.arg._operand_text()}[{self.index}]"


# ----------------------------------------------------------------------------------------------
# Formulas


class Formula(Node):
    """An STL formula. Combine with ``&`` (and), ``|`` (or), ``~`` (not), ``>>`` (implies)."""

    __slots__ = ()

    def __and__(self, other: Formula) -> Formula:
        return And(self, _as_formula(other, "&"))

    def __or__(self, other: Formula) -> Formula:
        return Or(self, _as_formula(other, "|"))

    def __invert__(self) -> Formula:
        return Not(self)

    def __rshift__(self, other: Formula) -> Formula:
        return Implies(self, _as_formula(other, ">>"))

    def implies(self, other: Formula) -> Formula:
        """``self -> other``."""
        return Implies(self, _as_formula(other, "implies"))

    def always(self, interval: tuple[float, float] | Interval | None = None) -> Formula:
        """``G_interval self``."""
        return Always(self, Interval.of(interval))

    def eventually(self, interval: tuple[float, float] | Interval | None = None) -> Formula:
        """``F_interval self``."""
        return Eventually(self, Interval.of(interval))

    def until(
        self, other: Formula, interval: tuple[float, float] | Interval | None = None
    ) -> Formula:
        """``self U_interval other``."""
        return Until(self, _as_formula(other, "until"), Interval.of(interval))

    def __bool__(self) -> NoReturn:
        raise TypeError(
            f"the formula {self} has no truth value: combine formulas with & | ~ and "
            "parenthesise comparisons, e.g. (x < 0.5) & (y > 0.1); evaluate with "
            "stlreward.robustness"
        )

    def _operand_text(self) -> str:
        """Text of this formula as the operand of a binary connective."""
        return f"({self})"

    def children(self) -> tuple[Formula, ...]:
        """The direct sub-formulas."""
        return ()


def _as_formula(value: object, operator: str) -> Formula:
    if isinstance(value, Formula):
        return value
    raise FormulaError(
        f"the operand of {operator!r} must be a formula, received {value!r}; "
        "compare an expression to get one (e.g. x > 0)"
    )


@dataclass(frozen=True, slots=True, repr=False)
class Interval:
    """A time interval ``[lo, hi]`` in time units; ``hi`` may be ``inf``.

    With sampling period ``dt`` the interval covers steps ``round(lo/dt) … round(hi/dt)``.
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
            raise IntervalError(f"interval [{lo}, {hi}] starts before 0: intervals look forward")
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
        """True for ``[0, inf)``, the interval of a bare ``G``/``F``/``U``."""
        return self.lo == 0 and math.isinf(self.hi)

    def steps(self, dt: float) -> tuple[int, int | None]:
        """The interval in steps of ``dt``: ``(lo, hi)`` with ``hi`` None when unbounded."""
        lo = round(self.lo / dt)
        hi = None if math.isinf(self.hi) else round(self.hi / dt)
        return lo, hi

    def __str__(self) -> str:
        return "" if self.is_unbounded else f"[{format_number(self.lo)}:{format_number(self.hi)}]"

    def __repr__(self) -> str:
        return f"Interval({format_number(self.lo)}, {format_number(self.hi)})"


Interval.UNBOUNDED = Interval()


@dataclass(frozen=True, slots=True, repr=False)
class Predicate(Formula):
    """``left op right`` with op in ``< <= > >= ==``."""

    left: Expr
    op: str
    right: Expr

    def __post_init__(self) -> None:
        if self.op not in COMPARISON_OPS:
            raise FormulaError(
                f"unknown comparison {self.op!r}; known: {', '.join(COMPARISON_OPS)}"
            )
        for side in (self.left, self.right):
            if not isinstance(side, Expr):
                raise FormulaError(f"a predicate compares expressions, received {side!r}")

    def __str__(self) -> str:
        return f"{self.left} {self.op} {self.right}"


@dataclass(frozen=True, slots=True, repr=False)
class Truth(Formula):
    """The constant formulas ``true`` (⊤ in every algebra) and ``false`` (⊥)."""

    value: bool

    def __str__(self) -> str:
        return "true" if self.value else "false"

    def _operand_text(self) -> str:
        return str(self)


TRUE = Truth(True)
FALSE = Truth(False)


@dataclass(frozen=True, slots=True, repr=False)
class Not(Formula):
    """``not arg``."""

    arg: Formula

    def __str__(self) -> str:
        return f"not({self.arg})"

    def _operand_text(self) -> str:
        return str(self)

    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)


@dataclass(frozen=True, slots=True, repr=False)
class _Binary(Formula):
    left: Formula
    right: Formula
    keyword: ClassVar[str] = ""

    def __str__(self) -> str:
        return f"{self.left._operand_text()} {self.keyword} {self.right._operand_text()}"

    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)


@dataclass(frozen=True, slots=True, repr=False)
class And(_Binary):
    """``left and right``."""

    keyword: ClassVar[str] = "and"


@dataclass(frozen=True, slots=True, repr=False)
class Or(_Binary):
    """``left or right``."""

    keyword: ClassVar[str] = "or"


@dataclass(frozen=True, slots=True, repr=False)
class Implies(_Binary):
    """``left implies right``."""

    keyword: ClassVar[str] = "implies"


@dataclass(frozen=True, slots=True, repr=False)
class _Temporal(Formula):
    arg: Formula
    interval: Interval = field(default=Interval.UNBOUNDED)
    keyword: ClassVar[str] = ""

    def __str__(self) -> str:
        return f"{self.keyword}{self.interval}({self.arg})"

    def _operand_text(self) -> str:
        return str(self)

    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)


@dataclass(frozen=True, slots=True, repr=False)
class Always(_Temporal):
    """``always[a:b] arg`` (G): ``arg`` holds at every step of the window."""

    keyword: ClassVar[str] = "always"


@dataclass(frozen=True, slots=True, repr=False)
class Eventually(_Temporal):
    """``eventually[a:b] arg`` (F): ``arg`` holds at some step of the window."""

    keyword: ClassVar[str] = "eventually"


@dataclass(frozen=True, slots=True, repr=False)
class Until(Formula):
    """``left until[a:b] right``: ``right`` at some τ of the window, ``left`` until then."""

    left: Formula
    right: Formula
    interval: Interval = field(default=Interval.UNBOUNDED)

    def __str__(self) -> str:
        return f"{self.left._operand_text()} until{self.interval} {self.right._operand_text()}"

    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)
