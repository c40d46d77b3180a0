"""What each semantics computes per update: window aggregates, until/since maps, connectives.

The monitor holds values in one of two forms: Python floats (one env under classical
robustness, the fast path) or NumPy arrays of shape ``(N,)`` (a batch, or any other semantics).
A :class:`Kernel` gives the operations of one algebra in one of those forms; a
:class:`WindowSpec` says how a window of G, F, H or O is aggregated: each sample is *lifted* to
an item, items are combined by an associative operation, and the aggregate is *finished* into
the operator's value, given how many steps the window holds. The offline engine's kernels
compute the same functions of the same windows, so the two agree (bit for bit where the
combining operation is exact, as min and max are; to rounding where it sums).

A semantics whose window operator is defined some other way (a user's subclass overriding
``always``, say) has no spec: the monitor cannot know its streaming form and refuses it.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from stlreward.errors import SemanticsError
from stlreward.semantics import AGM, Algebra, Cumulative, Filtering, Smooth
from stlreward.semantics.algebra import CLASSICAL, inherits

__all__ = ["Kernel", "WindowSpec", "UntilSpec"]

Value = Any
Function = Callable[..., Any]

_CLASSICAL_TYPE = type(CLASSICAL)


@dataclass(frozen=True)
class WindowSpec:
    """How a window's samples aggregate into the value of G, F, H or O.

    Attributes:
        lift: a sample's value to an item (a value, or a tuple of arrays).
        combine: ``combine(older, newer)``, associative, with ``identity`` neutral.
        identity: the item of no sample (also put in the slots of steps before a trace starts).
        finish: ``finish(aggregate, count)``: the operator's value from the window's aggregate
            and its number of steps inside the trace.
        components: how many arrays an item is (1: the item is the array itself).
    """

    lift: Function
    combine: Function
    identity: Any
    finish: Function
    components: int = 1


@dataclass(frozen=True)
class UntilSpec:
    """Until and since as sliding windows of maps ``y ↦ B ⊕ (A ⊗ y)`` (a semiring's).

    Attributes:
        oplus, otimes: the semiring's operations on values.
        top, bottom: ⊤ and ⊥.
        factor: the window spec of ⊗ over a window (the ``G φ`` of a window starting at lo > 0).
        finish: ``finish(total, count)``: the value from the semiring's sum over the window
            (filtering divides it by the window's steps).
    """

    oplus: Function
    otimes: Function
    top: float
    bottom: float
    factor: WindowSpec
    finish: Function


def _same(value: Value, count: Any) -> Value:
    return value


def _method(algebra: Algebra, name: str) -> Any:
    return getattr(type(algebra), name)


class Kernel:
    """The operations of ``algebra`` on values of one form (floats, or arrays of ``size``).

    Args:
        algebra: the semantics.
        size: None for Python floats (classical only), else the batch size N.
    """

    def __init__(self, algebra: Algebra, size: int | None) -> None:
        self.algebra = algebra
        self.size = size
        self.scalar = size is None
        # The fewest updates since a reset over the envs, set by the monitor before each
        # update's windows step: where every env is past its first steps, they skip the per-env
        # checks of those steps. 0 (nothing known) until then.
        self.least = 0
        if self.scalar and type(algebra) is not _CLASSICAL_TYPE:
            raise AssertionError("floats are the form of classical robustness only")
        alg = algebra
        if self.scalar:
            self.oplus: Function = max
            self.otimes: Function = min
            self.negation: Function = operator.neg
            self.conjunction: Function = min
            self.disjunction: Function = max
            self.implication: Function = _scalar_implication
            self.equivalence: Function = _scalar_equivalence
            self.exclusive_or: Function = _scalar_exclusive_or
        else:
            self.oplus = alg.oplus
            self.otimes = alg.otimes
            self.negation = alg.negate if inherits(alg, "negation") else alg.negation
            self.conjunction = alg.otimes if inherits(alg, "conjunction") else alg.conjunction
            self.disjunction = alg.oplus if inherits(alg, "disjunction") else alg.disjunction
            self.implication = alg.implication
            self.equivalence = alg.equivalence
            self.exclusive_or = alg.exclusive_or
        for name in ("next", "previous", "rise", "fall", "historically", "once", "since"):
            if not inherits(alg, name):
                raise SemanticsError(
                    f"the monitor cannot stream the semantics {alg.name!r}: it overrides "
                    f"{name}, whose streaming form the monitor cannot know; keep the base "
                    "Algebra's (the past operators follow from always, eventually and until)"
                )

    # -- values ---------------------------------------------------------------------------------
    def full(self, value: float) -> Value:
        """``value`` in this form (an array of N copies, or the float)."""
        if self.scalar:
            return float(value)
        return np.full(self.size, value)

    def where(self, condition: Any, yes: Value, no: Value) -> Value:
        """``yes`` where ``condition`` holds, else ``no`` (per env for arrays)."""
        if self.scalar:
            return yes if condition else no
        return np.where(condition, yes, no)

    def reset_item(self, item: Any, mask: Any, identity: Any) -> Any:
        """``item`` with ``identity`` in the slots of the envs in ``mask``."""
        if isinstance(item, tuple):
            return tuple(np.where(mask, i, v) for v, i in zip(item, identity, strict=True))
        return np.where(mask, identity, item)

    def lift_valid(self, spec: WindowSpec, value: Value, valid: Any) -> Any:
        """``spec.lift(value)``, with the identity where ``valid`` is false."""
        if self.scalar:
            return spec.lift(value) if valid else spec.identity
        item = spec.lift(value)
        valid = np.asarray(valid)
        if valid.all():
            return item
        return self.reset_item(item, ~valid, spec.identity)

    # -- windows --------------------------------------------------------------------------------
    def window(self, name: str) -> WindowSpec:
        """The spec of ``always`` / ``eventually`` (H and O use these on the past window).

        Raises:
            SemanticsError: the algebra defines the operator in a way the monitor cannot
                stream.
        """
        alg = self.algebra
        method = _method(alg, name)
        conjunctive = name == "always"
        if method is getattr(Algebra, name):
            op = self.otimes if conjunctive else self.oplus
            identity = alg.top if conjunctive else alg.bottom
            return WindowSpec(_same_value, op, self.full(identity), _same)
        if method is Filtering.eventually:
            return WindowSpec(_same_value, np.add, self.full(0.0), _filtering_mean)
        if method in (Smooth.always, Smooth.eventually):
            return _smooth_window(self, alg.temperature, conjunctive)  # type: ignore[attr-defined]
        if method in (AGM.always, AGM.eventually):
            return _agm_window(self, conjunctive)
        if method in (Cumulative.always, Cumulative.eventually):
            return _cumulative_window(self, conjunctive)
        raise SemanticsError(
            f"the monitor cannot stream {name} under the semantics {alg.name!r}: the algebra "
            f"overrides {name}, whose streaming form the monitor cannot know"
        )

    def until_spec(self, past: bool) -> UntilSpec | None:
        """The map spec of until (or since), or None where until has no such form (the
        monitor then evaluates the algebra's own until on the window: cost grows with it).

        Raises:
            SemanticsError: ``past`` and the algebra's until is not a semiring's.
        """
        alg = self.algebra
        method = _method(alg, "until")
        if method is Algebra.until and alg.distributive:
            return UntilSpec(
                self.oplus, self.otimes, alg.top, alg.bottom, self.window("always"), _same
            )
        if method is Filtering.until:
            product = WindowSpec(_same_value, np.multiply, self.full(1.0), _same)
            return UntilSpec(np.add, np.multiply, 1.0, 0.0, product, _filtering_mean)
        if past:
            raise SemanticsError(
                f"the monitor cannot stream since under the semantics {alg.name!r}: its "
                "until is not a semiring's (⊗ does not distribute over ⊕), so the value at t "
                "is no fold of the window and its cost would grow with the trace"
            )
        return None


def _same_value(value: Value) -> Value:
    return value


def _scalar_implication(left: float, right: float) -> float:
    return max(-left, right)


def _scalar_exclusive_or(left: float, right: float) -> float:
    # rtamt's xor |a - b|, 0 where the sides are equal (two equal infinities included)
    return 0.0 if left == right else abs(left - right)


def _scalar_equivalence(left: float, right: float) -> float:
    return 0.0 if left == right else -abs(left - right)


def _filtering_mean(total: Any, count: Any) -> Any:
    counts = np.broadcast_to(np.asarray(count, dtype=np.float64), np.shape(total))
    mean = np.divide(total, counts, out=np.zeros_like(total), where=counts > 0)
    return np.clip(mean, 0.0, 1.0, out=mean)


def _smooth_window(kernel: Kernel, temperature: float, conjunctive: bool) -> WindowSpec:
    """Smooth G and F: log-sum-exp of ∓ρ/T over the window, as the offline kernel reduces it."""
    t = temperature
    if conjunctive:
        return WindowSpec(
            lambda v: -v / t, np.logaddexp, kernel.full(-math.inf), lambda s, n: -t * s
        )
    return WindowSpec(lambda v: v / t, np.logaddexp, kernel.full(-math.inf), lambda s, n: t * s)


def _add3(older: tuple[Any, Any, Any], newer: tuple[Any, Any, Any]) -> tuple[Any, Any, Any]:
    return older[0] + newer[0], older[1] + newer[1], older[2] + newer[2]


def _agm_window(kernel: Kernel, conjunctive: bool) -> WindowSpec:
    """AGM's G (and F through ¬): sliding sums of violations, their sum and log(1 + ρ)."""
    zero = kernel.full(0.0)

    def lift(value: Any) -> tuple[Any, Any, Any]:
        v = value if conjunctive else -value
        arithmetic = value <= 0 if conjunctive else value > 0
        return (
            arithmetic.astype(np.float64),
            np.minimum(v, 0.0),
            np.log1p(np.maximum(v, 0.0)),
        )

    def finish(aggregate: tuple[Any, Any, Any], count: Any) -> Any:
        hits, negative, logs = aggregate
        steps = np.maximum(count, 1)
        out = np.where(hits > 0, negative / steps, np.expm1(logs / steps))
        return out if conjunctive else -out

    return WindowSpec(lift, _add3, (zero, zero, zero), finish, components=3)


def _cumulative_window(kernel: Kernel, conjunctive: bool) -> WindowSpec:
    """Cumulative's G (min of each part) and F (sum of each part), on the (ρ⁺, ρ⁻) pair."""
    from stlreward.semantics.cumulative import _pair, _parts

    if conjunctive:
        identity = (kernel.full(math.inf), kernel.full(0.0))

        def combine(older: tuple[Any, Any], newer: tuple[Any, Any]) -> tuple[Any, Any]:
            return np.minimum(older[0], newer[0]), np.minimum(older[1], newer[1])

    else:
        identity = (kernel.full(0.0), kernel.full(0.0))

        def combine(older: tuple[Any, Any], newer: tuple[Any, Any]) -> tuple[Any, Any]:
            return older[0] + newer[0], older[1] + newer[1]

    def lift(value: Any) -> tuple[Any, Any]:
        positive, negative = _parts(value)
        return np.array(positive, dtype=np.float64), np.array(negative, dtype=np.float64)

    def finish(aggregate: tuple[Any, Any], count: Any) -> Any:
        return _pair(*aggregate)

    return WindowSpec(lift, combine, identity, finish, components=2)
