"""The formula AST: small immutable values with structural equality and hashing.

Two families of nodes:

* :class:`Expr` — arithmetic over signals (``x``, ``pos - goal``, ``norm(v)``, ``abs(theta)``).
  Comparing expressions (``<``, ``<=``, ``>``, ``>=``, :meth:`Expr.eq`, :meth:`Expr.ne`) gives a
  :class:`Predicate`.
* :class:`Formula` — STL: predicates, the boolean connectives (not, and, or, implies, iff, xor),
  the future temporal operators ``always`` (G), ``eventually`` (F), ``until`` (U) and ``next``,
  their past duals ``historically`` (H), ``once`` (O), ``since`` (S) and ``prev``, and ``rise``
  and ``fall``, with intervals in time units.

``str(node)`` prints text in rtamt's syntax that :func:`stlreward.logic.parse` reads back to an
equal node, so formulas can be saved in configs and used as dict keys or test oracles. What makes
a node a value (equality, hashing, printing, pickling, all without recursion) is
:class:`~stlreward.logic.node.Node`'s; the words of the syntax and the printer are in
:mod:`stlreward.logic.syntax`, intervals in :mod:`stlreward.logic.interval`.

The operators of :class:`Expr` and :class:`Formula` (``x < 0.5``, ``phi & psi``,
``phi.always()``) build nodes of this module, so they stay beside them. This module knows
nothing about evaluation (see :mod:`stlreward.semantics`).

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

from stlreward.errors import FormulaError, UsageError
from stlreward.logic.interval import Interval

# _rebuilt and _Ref: pickled formulas may name them in this module.
from stlreward.logic.node import Node, _rebuilt, _Ref  # noqa: F401
from stlreward.logic.syntax import (
    ARITHMETIC_OPS,
    COMPARISON_OPS,
    FUNCTIONS,
    KEYWORDS,
    Piece,
    format_number,
)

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
    "Iff",
    "Xor",
    "Interval",
    "Always",
    "Eventually",
    "Until",
    "Historically",
    "Once",
    "Since",
    "Next",
    "Previous",
    "Rise",
    "Fall",
    "KEYWORDS",
    "as_expr",
    "format_number",
]

# ----------------------------------------------------------------------------------------------
# Arithmetic expressions


class Expr(Node):
    """An arithmetic expression over signals; compare it to get a :class:`Predicate`."""

    __slots__ = ()

    # Python's `==` stays structural equality (nodes are values); equality predicates are `eq`.
    def eq(self, other: Expr | float) -> Predicate:
        """The predicate ``self == other`` (robustness ``-|self - other|`` under classical)."""
        return Predicate(self, "==", as_expr(other))

    def ne(self, other: Expr | float) -> Predicate:
        """The predicate ``self !== other`` (robustness ``|self - other|`` under classical)."""
        return Predicate(self, "!==", as_expr(other))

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
        raise UsageError(
            f"the expression {self} has no truth value; compare it (e.g. {self} > 0) to make a "
            "predicate, and parenthesise comparisons: (x < 0.5) & (y > 0.1)"
        )


def as_expr(value: Expr | float) -> Expr:
    """Turn a Python number into a :class:`Constant`; pass expressions through."""
    if isinstance(value, Expr):
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise FormulaError(
            f"expected a signal expression or a number, received {value!r} ({type(value).__name__})"
        )
    return Constant(float(value))


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Signal(Expr):
    """A named signal, e.g. ``x`` or ``theta``; a vector signal is used via ``norm`` or ``v[i]``.

    A name is an identifier that is not a word of the syntax (:data:`KEYWORDS`: ``G``, ``F``,
    ``U``, ``X``, ``true``, ``abs``, …): the text of a formula could not tell them apart.
    """

    name: str

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise FormulaError(f"a signal name must be an identifier, received {self.name!r}")
        if self.name in KEYWORDS:
            raise FormulaError(
                f"{self.name!r} is a keyword of the formula syntax and cannot name a signal "
                f"(formulas print as text that must parse back); use another name, e.g. "
                f"{self.name + '_'!r} or {self.name.lower() + '_sig'!r}"
            )

    def _pieces(self) -> tuple[Piece, ...]:
        return (self.name,)

    def _atomic(self) -> bool:
        return True


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Constant(Expr):
    """A number. Unit suffixes (``2 deg``) are converted to radians when parsed."""

    value: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.value):
            raise FormulaError(f"a constant must be a finite number, received {self.value!r}")

    def __neg__(self) -> Expr:
        # Folding keeps `-0.5` one node whether it is parsed or built in Python.
        return Constant(-self.value)

    def _pieces(self) -> tuple[Piece, ...]:
        return (format_number(self.value),)

    def _atomic(self) -> bool:
        return not self.value < 0


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Neg(Expr):
    """Arithmetic negation ``-e``."""

    arg: Expr

    def _pieces(self) -> tuple[Piece, ...]:
        return ("-", (self.arg,))


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class BinOp(Expr):
    """``left op right`` for op in ``+ - * /`` and ``pow``."""

    op: str
    left: Expr
    right: Expr

    def __post_init__(self) -> None:
        if self.op not in ARITHMETIC_OPS:
            raise FormulaError(f"unknown arithmetic operator {self.op!r}")

    def _pieces(self) -> tuple[Piece, ...]:
        if self.op == "pow":
            return ("pow(", self.left, ", ", self.right, ")")
        # A chain of one operator prints flat: `a + b + c` reads back left-associated.
        chained = isinstance(self.left, BinOp) and self.left.op == self.op
        return (self.left if chained else (self.left,), f" {self.op} ", (self.right,))

    def _atomic(self) -> bool:
        return self.op == "pow"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Function(Expr):
    """``abs(e)``, ``sqrt(e)``, ``exp(e)`` elementwise, or ``norm(v)`` of a vector signal."""

    name: str
    arg: Expr

    def __post_init__(self) -> None:
        if self.name not in FUNCTIONS:
            raise FormulaError(f"unknown function {self.name!r}; known: {', '.join(FUNCTIONS)}")

    def _pieces(self) -> tuple[Piece, ...]:
        return (f"{self.name}(", self.arg, ")")

    def _atomic(self) -> bool:
        return True


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Component(Expr):
    """Component ``v[i]`` of a vector expression (0-based)."""

    arg: Expr
    index: int

    def __post_init__(self) -> None:
        if isinstance(self.index, bool) or not isinstance(self.index, int) or self.index < 0:
            raise FormulaError(
                f"a component index must be a non-negative integer, received {self.index!r}"
            )

    def _pieces(self) -> tuple[Piece, ...]:
        return ((self.arg,), f"[{self.index}]")

    def _atomic(self) -> bool:
        return True


# ----------------------------------------------------------------------------------------------
# Formulas


class Formula(Node):
    """An STL formula. Combine with ``&`` (and), ``|`` (or), ``~`` (not), ``>>`` (implies)."""

    __slots__ = ()

    def __and__(self, other: Formula | Expr) -> Formula:
        return And(self, _as_formula(other, "&"))

    def __or__(self, other: Formula | Expr) -> Formula:
        return Or(self, _as_formula(other, "|"))

    def __invert__(self) -> Formula:
        return Not(self)

    def __rshift__(self, other: Formula | Expr) -> Formula:
        return Implies(self, _as_formula(other, ">>"))

    def __xor__(self, other: Formula | Expr) -> Formula:
        return Xor(self, _as_formula(other, "^"))

    def implies(self, other: Formula | Expr) -> Formula:
        """``self -> other``."""
        return Implies(self, _as_formula(other, "implies"))

    def iff(self, other: Formula | Expr) -> Formula:
        """``self iff other``."""
        return Iff(self, _as_formula(other, "iff"))

    def xor(self, other: Formula | Expr) -> Formula:
        """``self xor other`` (also ``self ^ other``)."""
        return Xor(self, _as_formula(other, "xor"))

    def always(self, interval: tuple[float, float] | Interval | None = None) -> Formula:
        """``G_interval self``."""
        return Always(self, Interval.of(interval))

    def eventually(self, interval: tuple[float, float] | Interval | None = None) -> Formula:
        """``F_interval self``."""
        return Eventually(self, Interval.of(interval))

    def until(
        self, other: Formula | Expr, interval: tuple[float, float] | Interval | None = None
    ) -> Formula:
        """``self U_interval other``."""
        return Until(self, _as_formula(other, "until"), Interval.of(interval))

    def historically(self, interval: tuple[float, float] | Interval | None = None) -> Formula:
        """``H_interval self``: ``self`` at every step of the window in the past."""
        return Historically(self, Interval.of(interval))

    def once(self, interval: tuple[float, float] | Interval | None = None) -> Formula:
        """``O_interval self``: ``self`` at some step of the window in the past."""
        return Once(self, Interval.of(interval))

    def since(
        self, other: Formula | Expr, interval: tuple[float, float] | Interval | None = None
    ) -> Formula:
        """``self S_interval other``."""
        return Since(self, _as_formula(other, "since"), Interval.of(interval))

    def __bool__(self) -> NoReturn:
        raise UsageError(
            f"the formula {self} has no truth value: combine formulas with & | ~ and "
            "parenthesise comparisons, e.g. (x < 0.5) & (y > 0.1); evaluate with "
            "stlreward.robustness"
        )

    def children(self) -> tuple[Formula, ...]:
        """The direct sub-formulas."""
        return tuple(c for c in self._child_nodes() if isinstance(c, Formula))


def _as_formula(value: object, operator: str) -> Formula:
    """A formula, or an expression used as one: ``e`` means ``e > 0`` (rtamt: robustness = e)."""
    if isinstance(value, Formula):
        return value
    if isinstance(value, Expr):
        return Predicate(value, ">", Constant(0.0))
    raise FormulaError(
        f"the operand of {operator!r} must be a formula or an expression, received {value!r}"
    )


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Predicate(Formula):
    """``left op right`` with op in ``< <= > >= == !==``."""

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

    def _pieces(self) -> tuple[Piece, ...]:
        return (self.left, f" {self.op} ", self.right)


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Truth(Formula):
    """The constant formulas ``true`` (⊤ in every algebra) and ``false`` (⊥)."""

    value: bool

    def _pieces(self) -> tuple[Piece, ...]:
        return ("true" if self.value else "false",)

    def _atomic(self) -> bool:
        return True


TRUE = Truth(True)
FALSE = Truth(False)


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class _Prefix(Formula):
    """An operator written ``keyword(arg)``."""

    arg: Formula
    keyword: ClassVar[str] = ""

    def _pieces(self) -> tuple[Piece, ...]:
        return (f"{self.keyword}(", self.arg, ")")

    def _atomic(self) -> bool:
        return True


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Not(_Prefix):
    """``not arg``."""

    keyword: ClassVar[str] = "not"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Rise(_Prefix):
    """``rise(arg)``: arg holds now and did not at the previous step (rtamt: arg ∧ ¬ s_prev arg)."""

    keyword: ClassVar[str] = "rise"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Fall(_Prefix):
    """``fall(arg)``: arg does not hold now and did at the previous step (¬arg ∧ prev arg)."""

    keyword: ClassVar[str] = "fall"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class _Step(Formula):
    """An operator of one step, weak or strong: ``keywords[strong](arg)``."""

    arg: Formula
    strong: bool = False
    keywords: ClassVar[tuple[str, str]] = ("", "")

    def _pieces(self) -> tuple[Piece, ...]:
        return (f"{self.keywords[self.strong]}(", self.arg, ")")

    def _atomic(self) -> bool:
        return True


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Next(_Step):
    """``next arg``: arg at t + 1. Past the end of the trace the weak ``next`` is ⊤ and the
    strong ``s_next`` ⊥, as in rtamt."""

    keywords: ClassVar[tuple[str, str]] = ("next", "s_next")


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Previous(_Step):
    """``prev arg``: arg at t − 1. Before the start of the trace the weak ``prev`` is ⊤ and the
    strong ``s_prev`` ⊥, as in rtamt."""

    keywords: ClassVar[tuple[str, str]] = ("prev", "s_prev")


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class _Binary(Formula):
    left: Formula
    right: Formula
    keyword: ClassVar[str] = ""

    def _pieces(self) -> tuple[Piece, ...]:
        # A chain of one connective prints flat: `a and b and c` reads back left-associated.
        left = self.left if type(self.left) is type(self) else (self.left,)
        return (left, f" {self.keyword} ", (self.right,))


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class And(_Binary):
    """``left and right``."""

    keyword: ClassVar[str] = "and"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Or(_Binary):
    """``left or right``."""

    keyword: ClassVar[str] = "or"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Implies(_Binary):
    """``left implies right``."""

    keyword: ClassVar[str] = "implies"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Iff(_Binary):
    """``left iff right`` (classical, as rtamt: ``-|left - right|``)."""

    keyword: ClassVar[str] = "iff"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Xor(_Binary):
    """``left xor right`` (classical, as rtamt: ``|left - right|``)."""

    keyword: ClassVar[str] = "xor"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class _Temporal(Formula):
    arg: Formula
    interval: Interval = field(default=Interval.UNBOUNDED)
    keyword: ClassVar[str] = ""
    past: ClassVar[bool] = False

    def _pieces(self) -> tuple[Piece, ...]:
        return (f"{self.keyword}{self.interval}(", self.arg, ")")

    def _atomic(self) -> bool:
        return True


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Always(_Temporal):
    """``always[a:b] arg`` (G): ``arg`` holds at every step of ``[t+a, t+b]``."""

    keyword: ClassVar[str] = "always"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Eventually(_Temporal):
    """``eventually[a:b] arg`` (F): ``arg`` holds at some step of ``[t+a, t+b]``."""

    keyword: ClassVar[str] = "eventually"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Historically(_Temporal):
    """``historically[a:b] arg`` (H): ``arg`` holds at every step of ``[t-b, t-a]``."""

    keyword: ClassVar[str] = "historically"
    past: ClassVar[bool] = True


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Once(_Temporal):
    """``once[a:b] arg`` (O): ``arg`` holds at some step of ``[t-b, t-a]``."""

    keyword: ClassVar[str] = "once"
    past: ClassVar[bool] = True


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class _BinaryTemporal(Formula):
    left: Formula
    right: Formula
    interval: Interval = field(default=Interval.UNBOUNDED)
    keyword: ClassVar[str] = ""
    past: ClassVar[bool] = False

    def _pieces(self) -> tuple[Piece, ...]:
        return ((self.left,), f" {self.keyword}{self.interval} ", (self.right,))


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Until(_BinaryTemporal):
    """``left until[a:b] right``: ``right`` at some τ of ``[t+a, t+b]``, ``left`` on [t, τ)."""

    keyword: ClassVar[str] = "until"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Since(_BinaryTemporal):
    """``left since[a:b] right``: ``right`` at some τ of ``[t-b, t-a]``, ``left`` on (τ, t]."""

    keyword: ClassVar[str] = "since"
    past: ClassVar[bool] = True
