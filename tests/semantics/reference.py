"""A naive evaluator written straight from docs/design.md's definitions: loops over t, no kernels.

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
    Fall,
    Formula,
    Function,
    Historically,
    Iff,
    Implies,
    Neg,
    Next,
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
        iff: Callable[[float, float], float] | None = None,
        xor: Callable[[float, float], float] | None = None,
    ) -> None:
        self.atom, self.neg, self.conj, self.disj = atom, neg, conj, disj
        self.reduce_always, self.reduce_eventually, self.reduce_until = always, eventually, until
        self.top, self.bottom = top, bottom
        self.iff = iff or self._lattice_iff
        self.xor = xor or self._lattice_xor

    def _lattice_iff(self, a: float, b: float) -> float:
        """(a -> b) and (b -> a)."""
        return self.conj(self.disj(self.neg(a), b), self.disj(self.neg(b), a))

    def _lattice_xor(self, a: float, b: float) -> float:
        """(a and not b) or (not a and b)."""
        return self.disj(self.conj(a, self.neg(b)), self.conj(self.neg(a), b))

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


def _distance(a: float, b: float) -> float:
    return 0.0 if a == b else abs(a - b)


_LATTICE = {
    "atom": lambda m, strict: m,
    "neg": lambda v: -v,
    "conj": min,
    "disj": max,
    "always": lambda vs: min(vs, default=math.inf),
    "eventually": lambda vs: max(vs, default=-math.inf),
    "until": lambda vs: max(vs, default=-math.inf),
    "top": math.inf,
    "bottom": -math.inf,
}
#: max/min with iff and xor from them: what an Algebra built from max/min computes.
LATTICE = Semantics(**_LATTICE)
#: rtamt's: iff is -|a - b|, xor |a - b| (0 where the sides are equal, infinities included).
CLASSICAL = Semantics(**_LATTICE, iff=lambda a, b: -_distance(a, b), xor=_distance)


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


def _connective(phi: Formula, sem: Semantics, a: float, b: float) -> float:
    if isinstance(phi, And):
        return sem.conj(a, b)
    if isinstance(phi, Or):
        return sem.disj(a, b)
    if isinstance(phi, Iff):
        return sem.iff(a, b)
    if isinstance(phi, Xor):
        return sem.xor(a, b)
    return sem.disj(sem.neg(a), b)


def evaluate(
    phi: Formula, trace: dict[str, np.ndarray], sem: Semantics, t: int, dt: float = 1.0
) -> float:
    """ρ(phi, trace, t) by the definition."""
    length = len(next(iter(trace.values())))
    if isinstance(phi, Truth):
        return sem.top if phi.value else sem.bottom
    if isinstance(phi, Predicate):
        left, right = _expr(phi.left, trace, t), _expr(phi.right, trace, t)
        margin = {
            ">": left - right,
            ">=": left - right,
            "<": right - left,
            "<=": right - left,
            "==": -abs(left - right),
            "!==": abs(left - right),
        }[phi.op]
        return sem.atom(margin, phi.op in ("<", ">", "!=="))
    if isinstance(phi, Not):
        return sem.neg(evaluate(phi.arg, trace, sem, t, dt))
    if isinstance(phi, Next | Previous):
        tau = t + 1 if isinstance(phi, Next) else t - 1
        if 0 <= tau < length:
            return evaluate(phi.arg, trace, sem, tau, dt)
        return sem.bottom if phi.strong else sem.top
    if isinstance(phi, Rise):  # φ and not s_prev φ
        before = evaluate(Previous(phi.arg, strong=True), trace, sem, t, dt)
        return sem.conj(evaluate(phi.arg, trace, sem, t, dt), sem.neg(before))
    if isinstance(phi, Fall):  # not φ and prev φ
        before = evaluate(Previous(phi.arg), trace, sem, t, dt)
        return sem.conj(sem.neg(evaluate(phi.arg, trace, sem, t, dt)), before)
    if isinstance(phi, And | Or | Implies | Iff | Xor):
        a, b = evaluate(phi.left, trace, sem, t, dt), evaluate(phi.right, trace, sem, t, dt)
        return _connective(phi, sem, a, b)
    lo, hi = phi.interval.steps(dt)
    if isinstance(phi, Historically | Once | Since):  # τ in [t - hi, t - lo], inside the trace
        window = range(0 if hi is None else max(t - hi, 0), t - lo + 1)
    else:  # τ in [t + lo, t + hi], inside the trace
        window = range(t + lo, (length - 1 if hi is None else min(t + hi, length - 1)) + 1)
    if isinstance(phi, Always | Eventually | Historically | Once):
        values = [evaluate(phi.arg, trace, sem, tau, dt) for tau in window]
        universal = isinstance(phi, Always | Historically)
        return (sem.reduce_always if universal else sem.reduce_eventually)(values)
    if isinstance(phi, Until | Since):
        # until: φ on [t, τ); since: φ on (τ, t]
        def held(tau: int) -> range:
            return range(t, tau) if isinstance(phi, Until) else range(tau + 1, t + 1)

        terms = [
            sem.conj(
                evaluate(phi.right, trace, sem, tau, dt),
                sem.conj_all([evaluate(phi.left, trace, sem, k, dt) for k in held(tau)]),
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
