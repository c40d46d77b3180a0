"""Walking formulas: dispatch on node types, children, every node, the signals read, the
horizon, rewriting predicates.

The one place that knows how a formula's nodes hang together and which kinds of node there are,
for the offline compiler (:mod:`stlreward.semantics.evaluate`), the monitor's graph
(:mod:`stlreward.monitor`) and the rewrites of the shaping layer
(:func:`~stlreward.shaping.scale_predicates`). Every walk is iterative where formulas can be deep.

A compiler that turns each kind of node into something (a step, a streaming node) implements
:class:`FormulaVisitor` and :class:`ExprVisitor`, one ``visit_<kind>`` method per node class, and
calls :func:`dispatch`; mypy checks that no kind is missing.

Example:
    >>> from stlreward.logic import parse
    >>> from stlreward.logic.traversal import horizon, map_predicates, signals
    >>> spec = parse("G(F[0,2](x > 0) & norm(v) < 1)")
    >>> signals(spec), horizon(spec.arg, dt=1.0)
    (('x', 'v'), 2)
    >>> print(map_predicates(spec, lambda p: ~p))
    always(eventually[0:2](not(x > 0)) and not(norm(v) < 1))
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Collection, Mapping
from typing import Any, Protocol, TypeVar, overload

from stlreward.errors import FormulaError
from stlreward.logic._walk import children_first
from stlreward.logic.ast import (
    Always,
    And,
    BinOp,
    Component,
    Constant,
    Eventually,
    Expr,
    Fall,
    Formula,
    Function,
    Historically,
    Iff,
    Implies,
    Neg,
    Next,
    Node,
    Not,
    Once,
    Or,
    Predicate,
    Previous,
    Rise,
    Signal,
    Since,
    Truth,
    Until,
    Xor,
)

__all__ = [
    "EXPRESSIONS",
    "FORMULAS",
    "ExprVisitor",
    "FormulaVisitor",
    "children",
    "check_vector_operand",
    "children_first",
    "dispatch",
    "is_vector",
    "horizon",
    "looks_back",
    "map_predicates",
    "signals",
    "vector_signals",
    "walk",
]


R = TypeVar("R")
R_co = TypeVar("R_co", covariant=True)

#: The kinds of expression node, each visited by ``ExprVisitor.visit_<name in lower case>``.
EXPRESSIONS: tuple[type[Expr], ...] = (Signal, Constant, Neg, BinOp, Function, Component)
#: The kinds of formula node, each visited by ``FormulaVisitor.visit_<name in lower case>``.
FORMULAS: tuple[type[Formula], ...] = (
    Predicate,
    Truth,
    Not,
    And,
    Or,
    Implies,
    Iff,
    Xor,
    Rise,
    Fall,
    Next,
    Previous,
    Always,
    Eventually,
    Historically,
    Once,
    Until,
    Since,
)
_METHODS = {kind: f"visit_{kind.__name__.lower()}" for kind in (*EXPRESSIONS, *FORMULAS)}


class ExprVisitor(Protocol[R_co]):
    """One method per kind of expression node (:data:`EXPRESSIONS`); see :func:`dispatch`."""

    def visit_signal(self, node: Signal) -> R_co: ...
    def visit_constant(self, node: Constant) -> R_co: ...
    def visit_neg(self, node: Neg) -> R_co: ...
    def visit_binop(self, node: BinOp) -> R_co: ...
    def visit_function(self, node: Function) -> R_co: ...
    def visit_component(self, node: Component) -> R_co: ...


class FormulaVisitor(Protocol[R_co]):
    """One method per kind of formula node (:data:`FORMULAS`); see :func:`dispatch`.

    Kinds handled alike share one method under several names (``visit_and = visit_or = …``).
    """

    def visit_predicate(self, node: Predicate) -> R_co: ...
    def visit_truth(self, node: Truth) -> R_co: ...
    def visit_not(self, node: Not) -> R_co: ...
    def visit_and(self, node: And) -> R_co: ...
    def visit_or(self, node: Or) -> R_co: ...
    def visit_implies(self, node: Implies) -> R_co: ...
    def visit_iff(self, node: Iff) -> R_co: ...
    def visit_xor(self, node: Xor) -> R_co: ...
    def visit_rise(self, node: Rise) -> R_co: ...
    def visit_fall(self, node: Fall) -> R_co: ...
    def visit_next(self, node: Next) -> R_co: ...
    def visit_previous(self, node: Previous) -> R_co: ...
    def visit_always(self, node: Always) -> R_co: ...
    def visit_eventually(self, node: Eventually) -> R_co: ...
    def visit_historically(self, node: Historically) -> R_co: ...
    def visit_once(self, node: Once) -> R_co: ...
    def visit_until(self, node: Until) -> R_co: ...
    def visit_since(self, node: Since) -> R_co: ...


@overload
def dispatch(node: Formula, visitor: FormulaVisitor[R]) -> R: ...
@overload
def dispatch(node: Expr, visitor: ExprVisitor[R]) -> R: ...
def dispatch(node: Node, visitor: Any) -> Any:
    """``visitor``'s method for the kind of ``node``, applied to it (one ``visit_*`` call).

    A subclass of a node class is visited as that class.

    Example:
        >>> from stlreward.logic import parse
        >>> class Depth:
        ...     def visit_always(self, node): return 1 + dispatch(node.arg, self)
        ...     def visit_predicate(self, node): return 0
        >>> dispatch(parse("G(G(x > 0))"), Depth())
        2
    """
    for kind in type(node).__mro__:
        method = _METHODS.get(kind)
        if method is not None:
            return getattr(visitor, method)(node)
    raise FormulaError(f"{type(node).__name__} is not a kind of node ({node})")


def children(node: Node) -> tuple[Node, ...]:
    """The direct sub-nodes of ``node`` (sub-formulas and expressions), left to right."""
    return tuple(node._child_nodes())


def walk(root: Node) -> list[Node]:
    """Every node under ``root`` (``root`` included) in pre-order, left to right, iteratively."""
    out: list[Node] = []
    stack = [root]
    while stack:
        node = stack.pop()
        out.append(node)
        stack.extend(reversed(node._child_nodes()))
    return out


def signals(root: Node) -> tuple[str, ...]:
    """The names of the signals ``root`` reads, in the order they first appear."""
    return tuple(dict.fromkeys(node.name for node in walk(root) if isinstance(node, Signal)))


def vector_signals(formula: Formula) -> frozenset[str]:
    """Signals used under ``norm`` or ``[i]``.

    Raises:
        FormulaError: a signal is used both as a vector and as a scalar.
    """
    uses: dict[str, set[bool]] = {}
    stack: list[tuple[Node, bool]] = [(formula, False)]
    while stack:
        node, vector_context = stack.pop()
        if isinstance(node, Signal):
            uses.setdefault(node.name, set()).add(vector_context)
        inner = vector_context or is_scalarising(node)
        stack.extend((child, inner) for child in node._child_nodes())
    both = sorted(name for name, kinds in uses.items() if len(kinds) == 2)
    if both:
        raise FormulaError(
            f"signal '{both[0]}' is used both as a vector (under norm() or [i]) and as a scalar "
            f"in '{formula}'; a predicate compares scalars, such as norm({both[0]}) or a "
            f"component {both[0]}[i]"
        )
    return frozenset(name for name, kinds in uses.items() if True in kinds)


def is_scalarising(node: Node) -> bool:
    """Whether ``node`` turns a vector into a number (``norm(v)`` or ``v[i]``)."""
    return isinstance(node, Component) or (isinstance(node, Function) and node.name == "norm")


def is_vector(
    expr: Expr, vectors: Collection[str], known: Mapping[Expr, bool] | None = None
) -> bool:
    """Whether ``expr`` is vector-valued, given the names of the vector signals.

    Args:
        expr: an expression.
        vectors: the signals used as vectors (see :func:`vector_signals`).
        known: answers already found for sub-expressions (a compiler's, children first); the
            others are walked.
    """
    if isinstance(expr, Signal):
        return expr.name in vectors
    if is_scalarising(expr) or isinstance(expr, Constant):
        return False
    done = {} if known is None else known
    return any(
        done[child] if child in done else is_vector(child, vectors, done)
        for child in expr._child_nodes()
        if isinstance(child, Expr)
    )


def check_vector_operand(
    node: Function | Component, vectors: Collection[str], known: Mapping[Expr, bool] | None = None
) -> None:
    """Refuse ``norm(e)`` and ``e[i]`` where ``e`` is not vector-valued (see :func:`is_vector`).

    Raises:
        FormulaError: naming the expression and its operand.
    """
    if is_vector(node.arg, vectors, known):
        return
    if isinstance(node, Function):
        raise FormulaError(
            f"norm() takes a vector expression, but '{node.arg}' in '{node}' is a scalar"
        )
    raise FormulaError(
        f"'{node}' takes a component of '{node.arg}', which is not a vector expression"
    )


def looks_back(formula: Formula) -> bool:
    """Whether the value of ``formula`` at t reads samples before t (a past operator, ``prev``,
    ``rise`` or ``fall`` anywhere in it).

    Without one, the value at t depends on the samples from t to the trace's end only, so a
    window's values do not change when samples are put in front of it.

    Example:
        >>> from stlreward.logic import parse
        >>> looks_back(parse("G(F[0,2](x > 0))")), looks_back(parse("G(x > 0 -> O[0,2](y > 0))"))
        (False, True)
    """
    return any(
        isinstance(node, Historically | Once | Since | Previous | Rise | Fall)
        for node in walk(formula)
    )


def horizon(
    formula: Formula, dt: float, known: Mapping[Formula, int | None] | None = None
) -> int | None:
    """Steps past t that the value of ``formula`` at t reads (None: to the signal's end).

    Args:
        formula: any formula.
        dt: sampling period, in the formula's time units.
        known: horizons of sub-formulas already computed (the compiler's, children first);
            only the others are walked.
    """
    done = {} if known is None else known
    found: dict[Formula, int | None] = {}
    for node in children_first(formula, Formula.children, lambda f: f in done or f in found):
        inner = [found[c] if c in found else done[c] for c in node.children()]
        found[node] = _own_horizon(node, dt, inner)
    return found[formula]


def _own_horizon(formula: Formula, dt: float, inner: list[int | None]) -> int | None:
    """The horizon of ``formula`` from those of its sub-formulas, ``inner``."""
    if isinstance(formula, Predicate | Truth):
        return 0
    if any(h is None for h in inner):
        return None
    reach = [h for h in inner if h is not None]
    if isinstance(formula, Always | Eventually | Until):
        _, hi = formula.interval.steps(dt)
        return None if hi is None else hi + max(reach)
    if isinstance(formula, Next):
        return reach[0] + 1
    if isinstance(formula, Historically | Once | Since):
        lo, _ = formula.interval.steps(dt)
        reach[-1] -= lo  # the last operand is read at τ <= t - lo
    if isinstance(formula, Previous):
        reach[0] -= 1
    return max(0, *reach)


def map_predicates(formula: Formula, rewrite: Callable[[Predicate], Formula]) -> Formula:
    """``formula`` with every predicate p replaced by ``rewrite(p)``.

    Sub-formulas that no rewrite changes are kept (the same objects), and a sub-formula shared
    by several parents is rewritten once.
    """
    memo: dict[int, Formula] = {}

    def rebuilt(node: Formula) -> Formula:
        if id(node) in memo:
            return memo[id(node)]
        if isinstance(node, Predicate):
            new = rewrite(node)
        else:
            changes = {
                field.name: rebuilt(value)
                for field in dataclasses.fields(node)  # type: ignore[arg-type]
                if isinstance(value := getattr(node, field.name), Formula)
            }
            unchanged = all(changes[name] is getattr(node, name) for name in changes)
            new = node if unchanged else dataclasses.replace(node, **changes)  # type: ignore[type-var]
        memo[id(node)] = new
        return new

    return rebuilt(formula)
