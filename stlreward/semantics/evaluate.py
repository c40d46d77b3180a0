"""Evaluate formulas: compile once into a plan, then run the plan on signals.

:func:`compile_formula` turns a formula, an algebra and a sampling period into a :class:`Plan`:
a flat list of steps in dependency order, each a small closure over NumPy kernels. Identical
sub-formulas are computed once. The compiler walks the formula with an explicit stack, so a
formula of any depth (a chain of thousands of ``and``) compiles and runs. Running a plan costs
one Python call per AST node and validates the signals once, which keeps evaluation on a short
partial signal cheap.

Example:
    >>> import numpy as np, stlreward as sr
    >>> plan = sr.compile_formula("(x < 0.5) and eventually[0:2](y > 0.1)")
    >>> plan.signals
    ('x', 'y')
    >>> rho = plan({"x": np.array([0.1, 0.2, 0.3]), "y": np.array([0.0, 0.5, 0.0])})
    >>> [round(float(v), 2) for v in rho]
    [0.4, 0.3, -0.1]
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import FormulaError, IntervalError, SignalShapeError, SignalValueError
from stlreward.logic import (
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
    Interval,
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
    parse,
)
from stlreward.logic.ast import Node
from stlreward.logic.traversal import (
    check_vector_operand,
    children,
    children_first,
    dispatch,
    horizon,
    is_vector,
    looks_back,
    signals,
    vector_signals,
    walk,
)
from stlreward.semantics._inputs import prepare_signals
from stlreward.semantics._windows import reverse_time, sliding_reduce
from stlreward.semantics.algebra import Algebra, inherits
from stlreward.semantics.named import resolve_semantics

__all__ = ["Plan", "compile_formula", "robustness"]

Array = NDArray[np.float64]
Registers = list[Any]  # [shape, *signal arrays, *constants, *intermediate results]
Step = Callable[[Registers], Any]

_STRICT = {"<": True, ">": True, "<=": False, ">=": False, "==": False, "!==": True}


@dataclass(frozen=True, eq=False)
class Plan:
    """A formula compiled for one algebra and sampling period; call it on signals.

    Attributes:
        formula: the compiled formula.
        algebra: the semantics it computes.
        dt: the sampling period that turned intervals into steps.
        signals: the signal names the formula reads, in order of first use.
        vectors: the names of the signals used as vectors (through ``norm`` or ``v[i]``).
        horizon: steps ahead of t the formula reads (None if unbounded); past operators read
            behind t, which this does not count.
        looks_back: whether the value at t reads samples before t (a past operator, ``prev``,
            ``rise`` or ``fall``); without one, samples put in front of a trace leave the
            values of its own steps unchanged (every algebra's windows run from t on).
    """

    formula: Formula
    algebra: Algebra
    dt: float
    signals: tuple[str, ...]
    vectors: frozenset[str]
    horizon: int | None
    looks_back: bool
    _constants: tuple[float, ...]
    _steps: tuple[Step, ...]
    # The register each sub-formula's value lands in (explain reads them after a run).
    _slots: Mapping[Formula, int]

    def __call__(self, signals: Mapping[str, ArrayLike]) -> Array:
        """Robustness at every step.

        Args:
            signals: each name in :attr:`signals` mapped to an array of shape ``(*batch, T)``
                (``(*batch, T, k)`` for a vector signal). Other entries are ignored.

        Returns:
            Array of shape ``(*batch, T)``: the value of the formula at each step t, computed on
            the samples of the trace (from t to its end for the future fragment).

        Raises:
            MissingSignalError, SignalShapeError, SignalValueError: the signals do not fit.
        """
        result: Array = self._run(signals)[-1]
        return result

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Its steps are closures: a plan pickles as what it was compiled from.
        return compile_formula, (self.formula, self.algebra, self.dt)

    def _run(self, signals: Mapping[str, ArrayLike]) -> Registers:
        """Every register after one evaluation: the root's value last, each sub-formula's at
        its slot (before the algebra's readout)."""
        registers: Registers = prepare_signals(signals, self.signals, self.vectors)
        registers.extend(self._constants)
        for step in self._steps:
            registers.append(step(registers))
        return registers


def robustness(
    formula: Formula | str,
    signals: Mapping[str, ArrayLike],
    semantics: str | Algebra = "classical",
    dt: float = 1.0,
) -> Array:
    """Quantitative semantics of ``formula`` at every step of the signals.

    Args:
        formula: a :class:`~stlreward.logic.Formula` or its text.
        signals: signal name to samples, shape ``(*batch, T)`` or ``(*batch, T, k)`` for vectors.
        semantics: ``"classical"``, ``"filtering"``, ``"smooth"``, ``"agm"``, ``"cumulative"``
            or an :class:`Algebra`.
        dt: sampling period; an interval ``[a, b]`` covers steps ``a/dt … b/dt``.

    Returns:
        Array of shape ``(*batch, T)``.

    Example:
        >>> import numpy as np, stlreward as sr
        >>> t = np.arange(0, 2.001, 0.125)
        >>> float(sr.robustness("always(x >= -1)", {"x": np.sin(2 * np.pi * t)}, dt=0.125)[0])
        0.0
    """
    return compile_formula(formula, semantics, dt)(signals)


def compile_formula(
    formula: Formula | str, semantics: str | Algebra = "classical", dt: float = 1.0
) -> Plan:
    """Compile ``formula`` into a reusable :class:`Plan` (cached on its arguments).

    Raises:
        STLSyntaxError: the text does not parse.
        FormulaError: e.g. a vector expression in a predicate.
        IntervalError: an interval bound is not a whole number of sampling periods.
        SemanticsError: unknown semantics, or an operator the semantics does not define.
    """
    # Checked before the cache: dt=True would otherwise hit the entry of dt=1 (True == 1).
    # NumPy's scalars are numbers too (numbers.Real covers np.float32, np.int64, ...).
    if (
        isinstance(dt, bool | np.bool_)
        or not isinstance(dt, numbers.Real)
        or not (math.isfinite(dt) and dt > 0)
    ):
        raise FormulaError(f"dt must be a positive, finite number, received {dt!r}")
    return _compile_cached(formula, semantics, float(dt))


@lru_cache(maxsize=256)
def _compile_cached(formula: Formula | str, semantics: str | Algebra, dt: float) -> Plan:
    if isinstance(formula, str):
        formula = parse(formula)
    elif not isinstance(formula, Formula):
        raise FormulaError(f"expected a formula or its text, received {type(formula).__name__}")
    algebra = resolve_semantics(semantics)
    algebra.check(formula)
    return _Compiler(formula, algebra, float(dt)).plan()


def _steps_of(interval: Interval, dt: float, node: Formula) -> tuple[int, int | None]:
    """The interval in steps, by the rule of :meth:`~stlreward.logic.Interval.steps`.

    Raises:
        IntervalError: a bound is not a whole number of sampling periods.
    """
    try:
        return interval.steps(dt)
    except IntervalError as error:
        raise IntervalError(f"{error}, in '{node}'") from None


class _Compiler:
    """Walks the AST once, assigning each distinct node a register and a step.

    The step of each kind of node is made by its ``visit_*`` method (a
    :class:`~stlreward.logic.traversal.FormulaVisitor` and
    :class:`~stlreward.logic.traversal.ExprVisitor`), once its operands have registers.
    """

    def __init__(self, formula: Formula, algebra: Algebra, dt: float) -> None:
        self.formula = formula
        self.algebra = algebra
        self.dt = dt
        self.vectors = vector_signals(formula)
        self.signals: tuple[str, ...] = ()
        self.constants: list[float] = []
        self.steps: list[Step] = []
        self.registers: dict[object, int] = {}
        self.vector_nodes: dict[Expr, bool] = {}
        self.horizons: dict[Formula, int | None] = {}

    def plan(self) -> Plan:
        # Signals and constants sit in the first registers, so no step is spent loading them.
        self.signals = signals(self.formula)
        for name in self.signals:
            self.registers[Signal(name)] = len(self.registers) + 1
        constants = (node for node in walk(self.formula) if isinstance(node, Constant))
        for constant in dict.fromkeys(constants):
            self.registers[constant] = len(self.registers) + 1
            self.constants.append(constant.value)
        self.compile_all()
        if not inherits(self.algebra, "readout"):  # e.g. AGM: a value pair read out at the end
            readout, root = self.algebra.readout, self.registers[self.formula]
            self.steps.append(lambda r: readout(r[root]))
        return Plan(
            formula=self.formula,
            algebra=self.algebra,
            dt=self.dt,
            signals=self.signals,
            vectors=self.vectors,
            horizon=self.horizons[self.formula],
            looks_back=looks_back(self.formula),
            _constants=tuple(self.constants),
            _steps=tuple(self.steps),
            _slots={
                node: slot for node, slot in self.registers.items() if isinstance(node, Formula)
            },
        )

    def emit(self, node: object, step: Step) -> int:
        self.steps.append(step)
        register = len(self.signals) + len(self.constants) + len(self.steps)
        self.registers[node] = register
        return register

    def compile_all(self) -> None:
        """Emit a step for every node not in a register yet, children before parents."""
        root: Node = self.formula
        for node in children_first(root, children, self.registers.__contains__):
            if isinstance(node, Expr):
                self.vector_nodes[node] = is_vector(node, self.vectors, self.vector_nodes)
                self.emit(node, dispatch(node, self))
            else:
                assert isinstance(node, Formula)
                self.horizons[node] = horizon(node, self.dt, self.horizons)
                self.emit(node, dispatch(node, self))

    # -- formulas: one step each, reading the registers of its operands -----------------------
    def visit_predicate(self, node: Predicate) -> Step:
        left, right = self.registers[node.left], self.registers[node.right]
        # margin = r[a] - r[b]: positive where the predicate holds
        a, b = (right, left) if node.op in ("<", "<=") else (left, right)
        strict = _STRICT[node.op]
        predicate = self.algebra.predicate
        margin = _MARGINS.get(node.op, np.subtract)
        if not signals(node):  # constants only: broadcast to the signals' shape
            return lambda r: predicate(np.full(r[0], margin(r[a], r[b])), strict)
        if node.op in _MARGINS:
            return lambda r: predicate(margin(r[a], r[b]), strict)
        if self.algebra.predicate_is_margin:  # skip a call on the hot path of classical
            return lambda r: r[a] - r[b]
        return lambda r: predicate(r[a] - r[b], strict)

    def visit_truth(self, node: Truth) -> Step:
        value = self.algebra.top if node.value else self.algebra.bottom
        return lambda r: np.full(r[0], value)

    def visit_not(self, node: Not) -> Step:
        alg = self.algebra
        return self.unary(node, alg.negate if inherits(alg, "negation") else alg.negation)

    def visit_rise(self, node: Rise) -> Step:
        return self.unary(node, self.algebra.rise)

    def visit_fall(self, node: Fall) -> Step:
        return self.unary(node, self.algebra.fall)

    def visit_next(self, node: Next) -> Step:
        a, step, strong = self.registers[node.arg], self.algebra.next, node.strong
        return lambda r: step(r[a], strong)

    def visit_previous(self, node: Previous) -> Step:
        a, step, strong = self.registers[node.arg], self.algebra.previous, node.strong
        return lambda r: step(r[a], strong)

    def visit_and(self, node: And) -> Step:
        alg = self.algebra
        return self.binary(node, alg.otimes if inherits(alg, "conjunction") else alg.conjunction)

    def visit_or(self, node: Or) -> Step:
        alg = self.algebra
        return self.binary(node, alg.oplus if inherits(alg, "disjunction") else alg.disjunction)

    def visit_implies(self, node: Implies) -> Step:
        return self.binary(node, self.algebra.implication)

    def visit_iff(self, node: Iff) -> Step:
        return self.binary(node, self.algebra.equivalence)

    def visit_xor(self, node: Xor) -> Step:
        return self.binary(node, self.algebra.exclusive_or)

    def visit_always(self, node: Always) -> Step:
        return self.window(node, "always", conjunctive=True)

    def visit_eventually(self, node: Eventually) -> Step:
        return self.window(node, "eventually", conjunctive=False)

    def visit_historically(self, node: Historically) -> Step:
        return self.window(node, "historically", conjunctive=True)

    def visit_once(self, node: Once) -> Step:
        return self.window(node, "once", conjunctive=False)

    def visit_until(self, node: Until) -> Step:
        return self.interval_binary(node, self.algebra.until)

    def visit_since(self, node: Since) -> Step:
        return self.interval_binary(node, self.algebra.since)

    def unary(self, node: Not | Rise | Fall, op: Callable[[Any], Any]) -> Step:
        a = self.registers[node.arg]
        return lambda r: op(r[a])

    def binary(self, node: And | Or | Implies | Iff | Xor, op: Callable[[Any, Any], Any]) -> Step:
        a, b = self.registers[node.left], self.registers[node.right]
        return lambda r: op(r[a], r[b])

    def interval_binary(self, node: Until | Since, op: Callable[..., Any]) -> Step:
        a, b = self.registers[node.left], self.registers[node.right]
        lo, hi = _steps_of(node.interval, self.dt, node)
        return lambda r: op(r[a], r[b], lo, hi)

    def window(
        self, node: Always | Eventually | Historically | Once, name: str, conjunctive: bool
    ) -> Step:
        """G, F, H or O (``name``): a sliding ⊗ (``conjunctive``) or ⊕ over the window."""
        alg, a = self.algebra, self.registers[node.arg]
        lo, hi = _steps_of(node.interval, self.dt, node)
        future = "always" if conjunctive else "eventually"
        op, identity = (alg.otimes, alg.top) if conjunctive else (alg.oplus, alg.bottom)
        if inherits(alg, name) and inherits(alg, future) and isinstance(op, np.ufunc):
            if node.past:
                return lambda r: reverse_time(
                    sliding_reduce(op, reverse_time(r[a]), lo, hi, identity)
                )
            return lambda r: sliding_reduce(op, r[a], lo, hi, identity)
        window = getattr(alg, name)
        return lambda r: window(r[a], lo, hi)

    # -- expressions ---------------------------------------------------------------------------
    def is_vector(self, node: Expr) -> bool:
        return is_vector(node, self.vectors, self.vector_nodes)

    def visit_signal(self, node: Signal) -> Step:
        raise AssertionError(f"{node}: plan() puts every signal in a register before the steps")

    def visit_constant(self, node: Constant) -> Step:
        raise AssertionError(f"{node}: plan() puts every constant in a register before the steps")

    def visit_neg(self, node: Neg) -> Step:
        a = self.registers[node.arg]
        return lambda r: np.negative(r[a])

    def visit_binop(self, node: BinOp) -> Step:
        a, b = self.registers[node.left], self.registers[node.right]
        # float_power rounds as C's pow (and so rtamt's math.pow); np.power's SIMD loop can
        # differ in the last bit.
        ufunc = {
            "+": np.add,
            "-": np.subtract,
            "*": np.multiply,
            "/": np.divide,
            "pow": np.float_power,
        }[node.op]
        vector = self.is_vector(node)

        def step(r: Registers) -> Any:
            try:
                with np.errstate(all="ignore"):
                    out = ufunc(r[a], r[b])
            except ValueError as error:  # vectors of different lengths
                raise SignalShapeError(
                    f"cannot combine the operands of '{node}': shapes "
                    f"{np.shape(r[a])} and {np.shape(r[b])} ({error})"
                ) from None
            # Finite operands give a non-finite result only by overflow (or / and pow's
            # domain): refused alike for every operator.
            _check_finite(out, node, vector)
            return out

        return step

    def visit_function(self, node: Function) -> Step:
        a = self.registers[node.arg]
        if node.name == "norm":
            check_vector_operand(node, self.vectors, self.vector_nodes)
            return lambda r: np.sqrt(np.einsum("...k,...k->...", r[a], r[a]))
        if node.name == "abs":
            return lambda r: np.abs(r[a])
        ufunc = {"sqrt": np.sqrt, "exp": np.exp}[node.name]
        vector = self.is_vector(node)

        def step(r: Registers) -> Any:
            with np.errstate(all="ignore"):
                out = ufunc(r[a])
            _check_finite(out, node, vector)
            return out

        return step

    def visit_component(self, node: Component) -> Step:
        check_vector_operand(node, self.vectors, self.vector_nodes)
        a, index = self.registers[node.arg], node.index

        def step(r: Registers) -> Any:
            vector = r[a]
            if index >= vector.shape[-1]:
                raise SignalShapeError(
                    f"'{node}' takes component {index} of a vector with "
                    f"{vector.shape[-1]} components"
                )
            return vector[..., index]

        return step


def _equality_margin(left: Any, right: Any) -> Any:
    return -np.abs(left - right)


def _inequality_margin(left: Any, right: Any) -> Any:
    return np.abs(left - right)


# Margins other than a difference (rtamt: `==` is -|a - b|, `!==` is |a - b|).
_MARGINS = {"==": _equality_margin, "!==": _inequality_margin}


def _check_finite(values: Any, node: Expr, vector: bool) -> None:
    array = np.asarray(values)
    if np.isfinite(array).all():
        return
    bad = np.argwhere(~np.isfinite(array))[0]
    time_axis = -2 if vector else -1
    step = int(bad[time_axis]) if array.ndim else 0
    raise SignalValueError(
        f"'{node}' is not a finite number at step {step} (division by zero, overflow, or "
        "a value outside the function's domain)"
    )
