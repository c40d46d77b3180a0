"""A naive evaluator written straight from design.md's definitions: loops over t, no kernels.

The oracle for the filtering and smooth semantics (classical is held to rtamt as well) and for
user-defined algebras.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from stlreward.logic import (
    Always,
    And,
    BinOp,
    Constant,
    Eventually,
    Expr,
    Formula,
    Function,
    Implies,
    Neg,
    Not,
    Or,
    Predicate,
    Signal,
    Truth,
    Until,
)

Reduce = Callable[[list[float]], float]


class Semantics:
    """The operators of one semantics on Python floats."""

    def __init__(
        self,
        atom: Callable[[float, bool], float],
        neg: Callable[[float], float],
        conj: Callable[[float, float], float],
        disj: Callable[[float, float], float],
        always: Reduce,
        eventually: Reduce,
        until: Callable[[list[float]], float],  # reduces the terms ψ(τ) ⊗ ⊗φ(k<τ)
        top: float,
        bottom: float,
    ) -> None:
        self.atom, self.neg, self.conj, self.disj = atom, neg, conj, disj
        self.reduce_always, self.reduce_eventually, self.reduce_until = always, eventually, until
        self.top, self.bottom = top, bottom

    def conj_all(self, values: list[float]) -> float:
        out = self.top
        for v in values:
            out = self.conj(out, v)
        return out


def _fold(op: Callable[[float, float], float], identity: float) -> Reduce:
    def reduce(values: list[float]) -> float:
        out = identity
        for v in values:
            out = op(out, v)
        return out

    return reduce


CLASSICAL = Semantics(
    atom=lambda m, strict: m,
    neg=lambda v: -v,
    conj=min,
    disj=max,
    always=lambda vs: min(vs, default=math.inf),
    eventually=lambda vs: max(vs, default=-math.inf),
    until=lambda vs: max(vs, default=-math.inf),
    top=math.inf,
    bottom=-math.inf,
)


def _mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else 0.0


FILTERING = Semantics(
    atom=lambda m, strict: float(m > 0 if strict else m >= 0),
    neg=lambda v: 1.0 - v,
    conj=lambda a, b: a * b,
    disj=lambda a, b: a + b - a * b,
    always=lambda vs: math.prod(vs),
    eventually=_mean,
    until=_mean,
    top=1.0,
    bottom=0.0,
)


def smooth(temperature: float) -> Semantics:
    t = temperature

    def softmax(a: float, b: float) -> float:
        return t * float(np.logaddexp(a / t, b / t))

    def softmin(a: float, b: float) -> float:
        return -softmax(-a, -b)

    return Semantics(
        atom=lambda m, strict: m,
        neg=lambda v: -v,
        conj=softmin,
        disj=softmax,
        always=_fold(softmin, math.inf),
        eventually=_fold(softmax, -math.inf),
        until=_fold(softmax, -math.inf),
        top=math.inf,
        bottom=-math.inf,
    )


def _expr(node: Expr, trace: dict[str, np.ndarray], t: int) -> float:
    if isinstance(node, Signal):
        return float(trace[node.name][t])
    if isinstance(node, Constant):
        return node.value
    if isinstance(node, Neg):
        return -_expr(node.arg, trace, t)
    if isinstance(node, Function) and node.name == "abs":
        return abs(_expr(node.arg, trace, t))
    if isinstance(node, BinOp):
        a, b = _expr(node.left, trace, t), _expr(node.right, trace, t)
        return {"+": a + b, "-": a - b, "*": a * b, "/": a / b if b else math.nan}[node.op]
    raise NotImplementedError(node)


def evaluate(
    phi: Formula, trace: dict[str, np.ndarray], sem: Semantics, t: int, dt: float = 1.0
) -> float:
    """ρ(phi, trace, t) by the definition."""
    length = len(next(iter(trace.values())))
    if isinstance(phi, Truth):
        return sem.top if phi.value else sem.bottom
    if isinstance(phi, Predicate):
        left, right = _expr(phi.left, trace, t), _expr(phi.right, trace, t)
        margin = {">": left - right, ">=": left - right, "<": right - left, "<=": right - left,
                  "==": -abs(left - right)}[phi.op]  # fmt: skip
        return sem.atom(margin, phi.op in ("<", ">"))
    if isinstance(phi, Not):
        return sem.neg(evaluate(phi.arg, trace, sem, t, dt))
    if isinstance(phi, And | Or | Implies):
        a, b = evaluate(phi.left, trace, sem, t, dt), evaluate(phi.right, trace, sem, t, dt)
        if isinstance(phi, And):
            return sem.conj(a, b)
        if isinstance(phi, Or):
            return sem.disj(a, b)
        return sem.disj(sem.neg(a), b)
    lo, hi = phi.interval.steps(dt)
    last = length - 1 if hi is None else min(t + hi, length - 1)
    window = range(t + lo, last + 1)
    if isinstance(phi, Always | Eventually):
        values = [evaluate(phi.arg, trace, sem, tau, dt) for tau in window]
        return (sem.reduce_always if isinstance(phi, Always) else sem.reduce_eventually)(values)
    if isinstance(phi, Until):
        terms = [
            sem.conj(
                evaluate(phi.right, trace, sem, tau, dt),
                sem.conj_all([evaluate(phi.left, trace, sem, k, dt) for k in range(t, tau)]),
            )
            for tau in window
        ]
        return sem.reduce_until(terms)
    raise NotImplementedError(phi)


def evaluate_all(
    phi: Formula, trace: dict[str, np.ndarray], sem: Semantics, dt: float = 1.0
) -> np.ndarray:
    length = len(next(iter(trace.values())))
    return np.array([evaluate(phi, trace, sem, t, dt) for t in range(length)])
