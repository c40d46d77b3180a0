"""Algebras for STL's quantitative semantics (the paper's Definition 3: ⊕, ⊗, ⊤, ⊥ and negation).

An :class:`Algebra` says what each operator computes on arrays of values, shape ``(*batch, T)``:
predicates, ¬, ∧ (⊗), ∨ (⊕), the windowed G (⊗ over the window) and F (⊕ over the window),
until, and what follows from them: →, iff and xor from ∧, ∨, ¬; the past operators H, O and
since as the future ones on the time-reversed trace; next and prev as a shift that brings in
⊤ (weak) or ⊥ (strong) at the trace's end; rise and fall as rtamt defines them. The
evaluation engine (:mod:`stlreward.semantics.evaluate`) calls these methods and nothing else,
so a new semantics is a new algebra: build one from (⊕, ⊗, ⊤, ⊥, ¬), or subclass and override
a method (as :class:`Filtering` does for its averaging F).

Built in:

* ``CLASSICAL`` (max, min, +∞, −∞, −v): the robustness of Donzé & Maler; equals rtamt 0.4.10,
  whose iff is ``−|a − b|`` and xor ``|a − b|`` (not the lattice forms).
* ``FILTERING`` (the paper's (+, ×, 1, 0), normalised to stay in [0, 1]).
* :class:`Smooth` (classical with max/min replaced by log-sum-exp at a temperature).
* :class:`~stlreward.semantics.agm.AGM` and :class:`~stlreward.semantics.cumulative.Cumulative`
  (the literature's mean- and sum-based robustness, in their own modules).

Example:
    >>> import numpy as np, stlreward as sr
    >>> lukasiewicz = sr.Algebra(
    ...     oplus=lambda a, b: np.minimum(1.0, a + b),
    ...     otimes=lambda a, b: np.maximum(0.0, a + b - 1.0),
    ...     top=1.0, bottom=0.0, negate=lambda v: 1.0 - v,
    ...     predicate=lambda margin, strict: np.clip(0.5 + margin, 0.0, 1.0),
    ...     name="lukasiewicz")
    >>> rho = sr.robustness("eventually[0:2](x > 0)", {"x": np.array([-1.0, 0.2, -0.3, -1.0])},
    ...                     semantics=lukasiewicz)
    >>> [round(float(v), 3) for v in rho]
    [0.9, 0.9, 0.2, 0.0]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlreward.errors import SemanticsError
from stlreward.logic import Formula
from stlreward.semantics._windows import (
    Array,
    Elements,
    reverse_time,
    shift,
    sliding_fold,
    sliding_reduce,
    window_counts,
)
from stlreward.semantics.serial import by_value

__all__ = [
    "Algebra",
    "Filtering",
    "Smooth",
    "CLASSICAL",
    "FILTERING",
    "inherits",
]

BinaryOp = Callable[[Array, Array], Array]
UnaryOp = Callable[[Array], Array]
PredicateMap = Callable[[Array, bool], Array]


class Algebra:
    """Quantitative semantics from (⊕, ⊗, ⊤, ⊥, ¬), as in the paper's Definition 3.

    Args:
        oplus: ⊕, elementwise on arrays; used for ∨ and for F over a window. Associative and
            commutative, with ``bottom`` as neutral element.
        otimes: ⊗, elementwise; used for ∧ and for G over a window. Associative and
            commutative, with ``top`` as neutral element.
        top: ⊤, the value of G over an empty window.
        bottom: ⊥, the value of F or until over an empty window.
        negate: ¬, elementwise.
        predicate: maps a predicate's margin (``e1 - e2`` for ``e1 > e2``, ``e2 - e1`` for
            ``e1 < e2``, ``-|e1 - e2|`` for ``==``) and whether the comparison is strict to a
            value. Defaults to the margin itself (the paper's ρ(μ) = f(x(t))).
        distributive: declare that ⊗ distributes over ⊕ (a semiring, like max/min or +/×).
            Until then costs O(T log w) instead of O(T·w) for a window of w steps.
        name: shown in errors and reprs.

    NumPy ufuncs (``np.maximum``, ``np.add``, ...) as ⊕/⊗ make windowed G/F cost O(T) whatever
    the window; other callables cost O(T log w).

    Raises:
        SemanticsError: an argument is not callable or ⊤/⊥ is not a number.
    """

    def __init__(
        self,
        oplus: BinaryOp,
        otimes: BinaryOp,
        top: float,
        bottom: float,
        negate: UnaryOp,
        *,
        predicate: PredicateMap | None = None,
        distributive: bool = False,
        name: str = "custom",
    ) -> None:
        for label, op in (("oplus", oplus), ("otimes", otimes), ("negate", negate)):
            if not callable(op):
                raise SemanticsError(f"Algebra {label} must be callable, received {op!r}")
        if predicate is not None and not callable(predicate):
            raise SemanticsError(f"Algebra predicate must be callable, received {predicate!r}")
        try:
            self.top = float(top)
            self.bottom = float(bottom)
        except (TypeError, ValueError):
            raise SemanticsError(
                f"Algebra top and bottom must be numbers, received {top!r} and {bottom!r}"
            ) from None
        self.oplus = _checked(oplus, "oplus", name)
        self.otimes = _checked(otimes, "otimes", name)
        self.negate = _checked(negate, "negate", name)
        self._predicate = None if predicate is None else _checked(predicate, "predicate", name)
        self.distributive = distributive
        self.name = name

    @property
    def predicate_is_margin(self) -> bool:
        """True where a predicate's value is its margin (lets the engine skip a call)."""
        return self._predicate is None and type(self).predicate is Algebra.predicate

    def __repr__(self) -> str:
        return f"<Algebra {self.name}>"

    # -- the operators the engine calls; override to change one ---------------------------------
    def predicate(self, margin: Array, strict: bool) -> Array:
        """Value of a predicate whose margin is ``margin`` (positive where it holds)."""
        return margin if self._predicate is None else self._predicate(margin, strict)

    def negation(self, value: Array) -> Array:
        """¬ value."""
        result: Array = self.negate(value)
        return result

    def conjunction(self, left: Array, right: Array) -> Array:
        """left ∧ right = left ⊗ right."""
        result: Array = self.otimes(left, right)
        return result

    def disjunction(self, left: Array, right: Array) -> Array:
        """left ∨ right = left ⊕ right."""
        result: Array = self.oplus(left, right)
        return result

    def implication(self, left: Array, right: Array) -> Array:
        """left → right = ¬left ∨ right."""
        return self.disjunction(self.negation(left), right)

    def always(self, value: Array, lo: int, hi: int | None) -> Array:
        """G over steps ``t+lo … t+hi`` inside the trace: ⊗ of the values, ⊤ if empty."""
        return _window(self.otimes, self.top, value, lo, hi)

    def eventually(self, value: Array, lo: int, hi: int | None) -> Array:
        """F over steps ``t+lo … t+hi`` inside the trace: ⊕ of the values, ⊥ if empty."""
        return _window(self.oplus, self.bottom, value, lo, hi)

    def until(self, left: Array, right: Array, lo: int, hi: int | None) -> Array:
        """``⊕_{τ ∈ [t+lo, t+hi]} ( right(τ) ⊗ ⊗_{k=t}^{τ-1} left(k) )``, τ inside the trace."""
        if self.distributive:
            return _semiring_until(self, left, right, lo, hi)
        return _direct_until(self, left, right, lo, hi)

    def equivalence(self, left: Array, right: Array) -> Array:
        """left iff right = (left → right) ∧ (right → left)."""
        return self.conjunction(self.implication(left, right), self.implication(right, left))

    def exclusive_or(self, left: Array, right: Array) -> Array:
        """left xor right = (left ∧ ¬right) ∨ (¬left ∧ right)."""
        return self.disjunction(
            self.conjunction(left, self.negation(right)),
            self.conjunction(self.negation(left), right),
        )

    # The past operators are the future ones on the reversed trace: H over [t-hi, t-lo] is G
    # over [s+lo, s+hi] at s = T-1-t, and since's ⊗ over (τ, t] becomes until's over [s, σ).
    def historically(self, value: Array, lo: int, hi: int | None) -> Array:
        """H over steps ``t-hi … t-lo`` inside the trace: ⊗ of the values, ⊤ if empty."""
        return reverse_time(self.always(reverse_time(value), lo, hi))

    def once(self, value: Array, lo: int, hi: int | None) -> Array:
        """O over steps ``t-hi … t-lo`` inside the trace: ⊕ of the values, ⊥ if empty."""
        return reverse_time(self.eventually(reverse_time(value), lo, hi))

    def since(self, left: Array, right: Array, lo: int, hi: int | None) -> Array:
        """``⊕_{τ ∈ [t-hi, t-lo]} ( right(τ) ⊗ ⊗_{k=τ+1}^{t} left(k) )``, τ inside the trace."""
        return reverse_time(self.until(reverse_time(left), reverse_time(right), lo, hi))

    def next(self, value: Array, strong: bool) -> Array:
        """The value at t + 1; past the end ⊤ (weak ``next``) or ⊥ (strong ``s_next``)."""
        return shift(value, 1, self.bottom if strong else self.top)

    def previous(self, value: Array, strong: bool) -> Array:
        """The value at t − 1; before the start ⊤ (weak ``prev``) or ⊥ (strong ``s_prev``)."""
        return shift(value, -1, self.bottom if strong else self.top)

    def rise(self, value: Array) -> Array:
        """rise φ = φ ∧ ¬(s_prev φ), as rtamt: at step 0 it is φ ∧ ¬⊥."""
        return self.conjunction(value, self.negation(self.previous(value, strong=True)))

    def fall(self, value: Array) -> Array:
        """fall φ = ¬φ ∧ (prev φ), as rtamt: at step 0 it is ¬φ ∧ ⊤."""
        return self.conjunction(self.negation(value), self.previous(value, strong=False))

    # -- hooks for semantics whose values are not one number per step (cumulative's pair) ------
    def check(self, formula: Formula) -> None:
        """Called once per compiled formula; raise :class:`SemanticsError` for what is undefined.

        The base algebra defines every operator through its primitives, so it accepts all.
        """

    def readout(self, value: Array) -> Array:
        """The plan's output from the value the root formula computed (default: that value)."""
        return value


def inherits(algebra: Algebra, method: str) -> bool:
    """Whether ``algebra`` keeps the base :class:`Algebra`'s ``method``.

    The compilers then call the primitive it is made of (⊕, ⊗, a window kernel) directly: one
    Python frame less per node, which is most of the cost on short partial signals.
    """
    return getattr(type(algebra), method) is getattr(Algebra, method)


class _Checked:
    """A user's operator, whose failures and wrong results become a :class:`SemanticsError`.

    Without it an operator that raises surfaces as a foreign exception deep in the engine, and
    one that returns the wrong shape or complex numbers can yield a silently wrong robustness.
    """

    def __init__(self, op: Callable[..., Array], label: str, algebra: str) -> None:
        self.op, self.label, self.algebra = op, label, algebra

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # The user's operator by value: the docs' algebras are lambdas.
        op = by_value(self.op, f"algebra {self.algebra!r}'s {self.label}")
        return _Checked, (op, self.label, self.algebra)

    def __call__(self, *args: Any) -> Array:
        arrays = [arg for arg in args if not isinstance(arg, bool)]  # predicate's `strict`
        try:
            expected = np.broadcast_shapes(*(np.shape(arg) for arg in arrays))
            result = self.op(*args)
        except Exception as error:
            raise SemanticsError(
                f"algebra {self.algebra!r}: {self.label} raised {type(error).__name__}: {error}"
            ) from error
        if np.iscomplexobj(result):
            raise SemanticsError(f"algebra {self.algebra!r}: {self.label} returned complex values")
        try:
            out = np.asarray(result, dtype=np.float64)
        except (TypeError, ValueError):
            raise SemanticsError(
                f"algebra {self.algebra!r}: {self.label} returned {result!r}, not numbers"
            ) from None
        if out.shape != expected:
            raise SemanticsError(
                f"algebra {self.algebra!r}: {self.label} returned shape {out.shape} for "
                f"arguments of shape {expected}; an operator must work elementwise"
            )
        return out


def _checked(op: Callable[..., Array], label: str, algebra: str) -> Any:
    # NumPy ufuncs (which the engine's fast windows need to see as such) and the built-in
    # semantics' own operators (cumulative's are complex-valued pairs on purpose) are trusted;
    # anything else is checked at every call.
    module = getattr(op, "__module__", None) or ""
    if isinstance(op, np.ufunc) or module.startswith("stlreward.semantics"):
        return op
    return _Checked(op, label, algebra)


def _window(op: BinaryOp, identity: float, value: Array, lo: int, hi: int | None) -> Array:
    if isinstance(op, np.ufunc) and op.nin == 2:
        return sliding_reduce(op, value, lo, hi, identity)
    length = value.shape[-1]
    if lo >= length:
        return np.full_like(value, identity)
    width = length - lo if hi is None else min(hi - lo + 1, length - lo)
    (out,) = sliding_fold(
        lambda p, q: (op(p[0], q[0]),), (shift(value, lo, identity),), (identity,), width
    )
    return out


def _semiring_until(algebra: Algebra, left: Array, right: Array, lo: int, hi: int | None) -> Array:
    """Until in O(T log w) where ⊗ distributes over ⊕.

    Each step τ is the map f_τ(y) = right(τ) ⊕ (left(τ) ⊗ y); a map is a pair (A, B) meaning
    y ↦ B ⊕ (A ⊗ y), and (A1, B1) ∘ (A2, B2) = (A1 ⊗ A2, B1 ⊕ (A1 ⊗ B2)). Until over [t, t+w-1]
    is the B of the composed window applied to ⊥. A window starting at lo > 0 factors (by
    distributivity) into G over [t, t+lo-1] of ``left`` ⊗ the lo-shifted until over [0, hi-lo].
    """
    oplus, otimes = algebra.oplus, algebra.otimes
    length = left.shape[-1]
    if lo >= length:
        return np.full_like(left, algebra.bottom)
    width = length - lo if hi is None else min(hi - lo + 1, length - lo)

    def compose(first: Elements, second: Elements) -> Elements:
        return otimes(first[0], second[0]), oplus(first[1], otimes(first[0], second[1]))

    _, window = sliding_fold(compose, (left, right), (algebra.top, algebra.bottom), width)
    if lo == 0:
        return window
    result: Array = otimes(algebra.always(left, 0, lo - 1), shift(window, lo, algebra.bottom))
    return result


def _direct_until(algebra: Algebra, left: Array, right: Array, lo: int, hi: int | None) -> Array:
    """Until straight from its definition, one window offset d = τ - t at a time: O(T·w)."""
    length = left.shape[-1]
    last = length - 1 if hi is None else min(hi, length - 1)
    result = np.full_like(left, algebra.bottom)
    prefix = np.full_like(left, algebra.top)  # ⊗ of left over [t, t+d-1]
    for d in range(last + 1):
        n = length - d
        if d >= lo:
            result[..., :n] = algebra.oplus(
                result[..., :n], algebra.otimes(right[..., d:], prefix[..., :n])
            )
        prefix[..., :n] = algebra.otimes(prefix[..., :n], left[..., d:])
    return result


def _probabilistic_or(a: Array, b: Array) -> Array:
    return a + b - a * b


def _complement(value: Array) -> Array:
    return 1.0 - value


class Filtering(Algebra):
    """The filtering semantics: the paper's (+, ×, 1, 0), normalised to stay in [0, 1].

    A predicate is 1 where it holds and 0 where not; ¬v = 1 − v; a ∧ b = a·b;
    a ∨ b = a + b − a·b; G is the product over the window (1 if empty); F is the mean over the
    window's steps inside the trace (0 if empty): a square filtering kernel normalised over the
    samples available; φ U ψ is the mean over τ in the window of ψ(τ)·Π_{k=t}^{τ-1} φ(k).
    """

    def __init__(self) -> None:
        super().__init__(
            oplus=_probabilistic_or,
            otimes=np.multiply,
            top=1.0,
            bottom=0.0,
            negate=_complement,
            distributive=False,
            name="filtering",
        )

    def predicate(self, margin: Array, strict: bool) -> Array:
        holds = margin > 0 if strict else margin >= 0
        return holds.astype(np.float64)

    def eventually(self, value: Array, lo: int, hi: int | None) -> Array:
        total = sliding_reduce(np.add, value, lo, hi, 0.0)
        return _mean(total, window_counts(value.shape[-1], lo, hi))

    def until(self, left: Array, right: Array, lo: int, hi: int | None) -> Array:
        total = _semiring_until(_SUM_PRODUCT, left, right, lo, hi)
        return _mean(total, window_counts(left.shape[-1], lo, hi))


def _mean(total: Array, counts: NDArray[np.int64]) -> Array:
    mean = np.divide(total, counts, out=np.zeros_like(total), where=counts > 0)
    # Block sums can round a hair past 1 (or below 0); the semantics promise [0, 1].
    return np.clip(mean, 0.0, 1.0, out=mean)


# The (+, ×) semiring that filtering's until sums over before normalising.
_SUM_PRODUCT = Algebra(np.add, np.multiply, 1.0, 0.0, np.negative, distributive=True, name="sum")


class Smooth(Algebra):
    """Classical robustness with max and min replaced by log-sum-exp at ``temperature``.

    ``a ∨ b = T·log(e^{a/T} + e^{b/T})`` and ``a ∧ b = −T·log(e^{−a/T} + e^{−b/T})``; windows
    reduce the same way over all their steps. As the temperature goes to 0 the values approach
    classical robustness; the soft max is always at least the max (and the soft min at most the
    min), by at most T·log(n) over n values. Until follows its definition directly (log-sum-exp
    does not distribute over its dual), O(T·w) for a window of w steps.

    Args:
        temperature: T > 0, in the signals' units.
    """

    def __init__(self, temperature: float = 1.0) -> None:
        if not (isinstance(temperature, int | float) and math.isfinite(temperature)) or (
            temperature <= 0
        ):
            raise SemanticsError(
                f"smooth semantics needs a positive, finite temperature, received {temperature!r}"
            )
        self.temperature = float(temperature)
        super().__init__(
            oplus=self._softmax,
            otimes=self._softmin,
            top=math.inf,
            bottom=-math.inf,
            negate=np.negative,
            name=f"smooth(temperature={self.temperature:g})",
        )

    def _softmax(self, a: Array, b: Array) -> Array:
        t = self.temperature
        return t * np.logaddexp(a / t, b / t)

    def _softmin(self, a: Array, b: Array) -> Array:
        t = self.temperature
        return -t * np.logaddexp(-a / t, -b / t)

    def always(self, value: Array, lo: int, hi: int | None) -> Array:
        t = self.temperature
        return -t * sliding_reduce(np.logaddexp, -value / t, lo, hi, -math.inf)

    def eventually(self, value: Array, lo: int, hi: int | None) -> Array:
        t = self.temperature
        return t * sliding_reduce(np.logaddexp, value / t, lo, hi, -math.inf)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Smooth) and other.temperature == self.temperature

    def __hash__(self) -> int:
        return hash(("smooth", self.temperature))


class _Classical(Algebra):
    """(max, min, +∞, −∞, −v), with rtamt's iff and xor.

    rtamt 0.4.10 defines ``a iff b`` as ``−|a − b|`` and ``a xor b`` as ``|a − b|``: 0 where the
    sides are equal, whatever their sign, and never positive (resp. negative). Where both sides
    are the same infinity rtamt computes ∞ − ∞ = NaN; here they are equal, so 0.
    """

    def __init__(self) -> None:
        super().__init__(
            np.maximum,
            np.minimum,
            math.inf,
            -math.inf,
            np.negative,
            distributive=True,
            name="classical",
        )

    def equivalence(self, left: Array, right: Array) -> Array:
        return -self.exclusive_or(left, right)

    def exclusive_or(self, left: Array, right: Array) -> Array:
        with np.errstate(invalid="ignore"):
            distance = np.abs(np.subtract(left, right))
        return np.where(left == right, 0.0, distance)


CLASSICAL: Algebra = _Classical()
FILTERING = Filtering()
