"""AGM and cumulative robustness by their definitions: Python floats, loops over t, no kernels.

Written from docs/semantics.md (Mehdipour, Vasile & Belta 2019; Haghighi, Mehdipour, Bartocci &
Belta 2019), independently of stlreward.semantics.agm and .cumulative, as their oracle.
"""

from __future__ import annotations

import math

import numpy as np

from stlreward.logic import (
    Always,
    And,
    Eventually,
    Formula,
    Implies,
    Not,
    Or,
    Predicate,
    Truth,
    Until,
)
from tests.semantics.reference import _expr

Trace = dict[str, np.ndarray]
Pair = tuple[float, float]


def _margin(phi: Predicate, trace: Trace, t: int) -> float:
    left, right = _expr(phi.left, trace, t), _expr(phi.right, trace, t)
    return {
        ">": left - right,
        ">=": left - right,
        "<": right - left,
        "<=": right - left,
        "==": -abs(left - right),
        "!==": abs(left - right),
    }[phi.op]


def _window(phi: Always | Eventually | Until, t: int, length: int, dt: float) -> range:
    lo, hi = phi.interval.steps(dt)
    last = length - 1 if hi is None else min(t + hi, length - 1)
    return range(t + lo, last + 1)


# -- AGM -----------------------------------------------------------------------------------------
# (Π (1 + v))^{1/m} − 1 written with log1p/expm1: the product form rounds 1 + 1e-300 to 1, and
# a positive value must not come out as 0 (that would switch a conjunction's case).
def _geometric(values: list[float]) -> float:
    return math.expm1(sum(math.log1p(v) for v in values) / len(values))


def agm_and(values: list[float]) -> float:
    if all(v > 0 for v in values):
        return _geometric(values)
    return sum(min(v, 0.0) for v in values) / len(values)


def agm_or(values: list[float]) -> float:
    if any(v > 0 for v in values):
        return sum(max(v, 0.0) for v in values) / len(values)
    return -_geometric([-v for v in values])  # 1 − (Π (1 − v))^{1/m}


def agm(phi: Formula, trace: Trace, t: int, dt: float = 1.0, scale: float = 1.0) -> float:
    length = len(next(iter(trace.values())))

    def rho(f: Formula, s: int) -> float:
        return agm(f, trace, s, dt, scale)

    if isinstance(phi, Truth):
        return 1.0 if phi.value else -1.0
    if isinstance(phi, Predicate):
        return min(1.0, max(-1.0, _margin(phi, trace, t) / scale))
    if isinstance(phi, Not):
        return -rho(phi.arg, t)
    if isinstance(phi, And):
        return agm_and([rho(phi.left, t), rho(phi.right, t)])
    if isinstance(phi, Or):
        return agm_or([rho(phi.left, t), rho(phi.right, t)])
    if isinstance(phi, Implies):
        return agm_or([-rho(phi.left, t), rho(phi.right, t)])
    window = _window(phi, t, length, dt)
    if isinstance(phi, Always):
        return agm_and([rho(phi.arg, s) for s in window]) if window else 1.0
    if isinstance(phi, Eventually):
        return agm_or([rho(phi.arg, s) for s in window]) if window else -1.0
    if isinstance(phi, Until):
        terms = []
        for tau in window:
            psi = rho(phi.right, tau)
            before = [rho(phi.left, k) for k in range(t, tau)]
            terms.append(agm_and([agm_and(before), psi]) if before else psi)
        return agm_or(terms) if terms else -1.0
    raise NotImplementedError(phi)


# -- cumulative ----------------------------------------------------------------------------------
def _parts(value: float) -> Pair:
    return max(value, 0.0), min(value, 0.0)


def cumulative(phi: Formula, trace: Trace, t: int, dt: float = 1.0) -> Pair:
    """(ρ⁺, ρ⁻) at t."""
    length = len(next(iter(trace.values())))

    def rho(f: Formula, s: int) -> Pair:
        return cumulative(f, trace, s, dt)

    if isinstance(phi, Truth):
        return _parts(math.inf if phi.value else -math.inf)
    if isinstance(phi, Predicate):
        return _parts(_margin(phi, trace, t))
    if isinstance(phi, Not):
        positive, negative = rho(phi.arg, t)
        return -negative, -positive
    if isinstance(phi, And | Or | Implies):
        a, b = rho(phi.left, t), rho(phi.right, t)
        if isinstance(phi, Implies):
            a = (-a[1], -a[0])
        pick = min if isinstance(phi, And) else max
        return pick(a[0], b[0]), pick(a[1], b[1])
    window = _window(phi, t, length, dt)
    if isinstance(phi, Always):
        values = [rho(phi.arg, s) for s in window]
        positive = min((v[0] for v in values), default=math.inf)
        return positive, min((v[1] for v in values), default=0.0)
    if isinstance(phi, Eventually):
        if not window:
            return _parts(-math.inf)
        values = [rho(phi.arg, s) for s in window]
        return sum(v[0] for v in values), sum(v[1] for v in values)
    if isinstance(phi, Until):
        if not window:
            return _parts(-math.inf)
        positive = negative = 0.0
        for tau in window:
            psi = rho(phi.right, tau)
            before = [rho(phi.left, k) for k in range(t, tau)]
            # min over no step is +∞, whose parts are (+∞, 0)
            positive += min([psi[0]] + [v[0] for v in before])
            negative += min([psi[1]] + [v[1] for v in before] + [0.0])
        return positive, negative
    raise NotImplementedError(phi)


def agm_all(phi: Formula, trace: Trace, dt: float = 1.0, scale: float = 1.0) -> np.ndarray:
    length = len(next(iter(trace.values())))
    return np.array([agm(phi, trace, t, dt, scale) for t in range(length)])


def cumulative_all(phi: Formula, trace: Trace, dt: float = 1.0) -> np.ndarray:
    """Shape (T, 2): (ρ⁺, ρ⁻) at every step."""
    length = len(next(iter(trace.values())))
    return np.array([cumulative(phi, trace, t, dt) for t in range(length)])
