"""The monitor's expressions: each a function of one sample's values (the input tuple).

Predicates read these functions at every update; on floats (a single env under classical
robustness) they compute with Python's own operators, on arrays with NumPy's, as the offline
engine does.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from stlreward.errors import SignalShapeError
from stlreward.logic import BinOp, Component, Constant, Expr, Function, Neg, Predicate, Signal
from stlreward.logic.traversal import check_vector_operand, dispatch, is_vector

__all__ = ["Expressions", "NotFinite", "Reader"]

#: An expression's value from the input tuple (the sample's values, in the graph's order).
Reader = Callable[[Any], Any]


class NotFinite(Exception):
    """An expression gave a non-finite number (the monitor re-raises it naming the step)."""

    def __init__(self, node: Expr, values: Any) -> None:
        super().__init__(str(node))
        self.node = node
        self.values = values


class Expressions:
    """The :class:`Reader` of each expression (an
    :class:`~stlreward.logic.traversal.ExprVisitor`).

    Args:
        signals: the signal names, in the input tuple's order.
        vectors: the names of the vector signals.
        scalar: whether values are Python floats (else arrays, one entry per env).
    """

    def __init__(self, signals: tuple[str, ...], vectors: frozenset[str], scalar: bool) -> None:
        self.signals, self.vectors, self.scalar = signals, vectors, scalar

    def __call__(self, expr: Expr) -> Reader:
        return dispatch(expr, self)

    def margin(self, node: Predicate) -> Reader:
        """How far ``node`` holds: positive where it does (rtamt: ``==`` is ``-|a - b|``)."""
        left, right = self(node.left), self(node.right)
        if node.op in ("<", "<="):
            return _binary(operator.sub, right, left)
        if node.op in (">", ">="):
            return _binary(operator.sub, left, right)
        absolute = abs if self.scalar else np.abs
        if node.op == "==":
            return _compose(lambda v: -absolute(v), _binary(operator.sub, left, right))
        return _compose(absolute, _binary(operator.sub, left, right))

    def is_vector(self, expr: Expr) -> bool:
        return is_vector(expr, self.vectors)

    def visit_signal(self, expr: Signal) -> Reader:
        return operator.itemgetter(self.signals.index(expr.name))

    def visit_constant(self, expr: Constant) -> Reader:
        value = expr.value
        return lambda x: value

    def visit_neg(self, expr: Neg) -> Reader:
        inner = self(expr.arg)
        return lambda x: -inner(x)

    def visit_binop(self, expr: BinOp) -> Reader:
        left, right = self(expr.left), self(expr.right)
        if expr.op in ("+", "-", "*"):
            op = {"+": operator.add, "-": operator.sub, "*": operator.mul}[expr.op]
            return _binary(op, left, right)
        ufunc = np.divide if expr.op == "/" else np.float_power
        scalar = self.scalar and not self.is_vector(expr)

        def checked(x: Any) -> Any:
            with np.errstate(all="ignore"):
                out = ufunc(left(x), right(x))
            if not np.isfinite(out).all():
                raise NotFinite(expr, out)
            return float(out) if scalar else out

        return checked

    def visit_function(self, expr: Function) -> Reader:
        inner = self(expr.arg)
        scalar = self.scalar
        if expr.name == "norm":
            check_vector_operand(expr, self.vectors)

            def norm(x: Any) -> Any:
                v = inner(x)
                out = np.sqrt(np.einsum("...k,...k->...", v, v))
                return float(out) if scalar else out

            return norm
        if expr.name == "abs":
            absolute = abs if scalar and not self.is_vector(expr) else np.abs
            return _compose(absolute, inner)
        ufunc = {"sqrt": np.sqrt, "exp": np.exp}[expr.name]
        as_float = scalar and not self.is_vector(expr)

        def checked(x: Any) -> Any:
            with np.errstate(all="ignore"):
                out = ufunc(inner(x))
            if not np.isfinite(out).all():
                raise NotFinite(expr, out)
            return float(out) if as_float else out

        return checked

    def visit_component(self, expr: Component) -> Reader:
        check_vector_operand(expr, self.vectors)
        inner, index = self(expr.arg), expr.index
        scalar = self.scalar

        def component(x: Any) -> Any:
            v = inner(x)
            if index >= v.shape[-1]:
                raise SignalShapeError(
                    f"'{expr}' takes component {index} of a vector with {v.shape[-1]} components"
                )
            return float(v[..., index]) if scalar else v[..., index]

        return component


def _binary(op: Callable[[Any, Any], Any], left: Reader, right: Reader) -> Reader:
    return lambda x: op(left(x), right(x))


def _compose(outer: Callable[[Any], Any], inner: Reader) -> Reader:
    return lambda x: outer(inner(x))
