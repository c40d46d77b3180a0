"""The monitor's evaluation graph: one node per distinct sub-formula, updated once per sample.

Every node has a *delay* d: after the n-th update of an env its value is that of step
``n - 1 - d`` (a step that does not exist yet while ``n <= d``). A predicate has delay 0; a future
window ``[a, b]`` adds b (its value at t needs its operand up to t + b); ``next`` adds 1; a past
window ``[a, b]`` takes a away (its operand is read at t − a at the latest), never below 0. The
operands of a connective are brought to the larger delay through delay lines. The root's delay
is the formula's horizon in steps (:func:`stlreward.logic.traversal.horizon`).

Values of steps that do not exist yet are computed but never read: a future window only yields
a value once every step of it exists, and a past window lifts the samples of steps before the
trace's start (or before an env's reset) to its identity.
"""

from __future__ import annotations

import operator
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from stlreward.errors import FormulaError, SignalShapeError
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
from stlreward.logic.traversal import is_scalarising
from stlreward.monitor._kernels import Kernel, UntilSpec, WindowSpec, _inherits, _same
from stlreward.monitor._windows import TwoStacks

__all__ = ["Graph", "NotFinite", "build"]

Registers = list[Any]


class NotFinite(Exception):
    """An expression gave a non-finite number (the monitor re-raises it naming the step)."""

    def __init__(self, node: Expr, values: Any) -> None:
        super().__init__(str(node))
        self.node = node
        self.values = values


class _Node:
    """A sub-formula's value, one step per update. ``_STATE`` names what a checkpoint holds."""

    _STATE: tuple[str, ...] = ()
    delay = 0

    def step(self, r: Registers, n: Any) -> Any:
        raise NotImplementedError

    def reset(self, mask: Any) -> None:
        """Forget the envs in ``mask`` (all of them where ``mask`` is None)."""


class _Constant(_Node):
    def __init__(self, value: Any) -> None:
        self.value = value

    def step(self, r: Registers, n: Any) -> Any:
        return self.value


class _Predicate(_Node):
    def __init__(
        self,
        margin: Callable[[Any], Any],
        predicate: Any,
        strict: bool,
        source: Predicate | None = None,
    ) -> None:
        self.margin, self.predicate, self.strict = margin, predicate, strict
        self.source = source  # the compiled update writes the margin inline from it

    def step(self, r: Registers, n: Any) -> Any:
        if self.predicate is None:
            return self.margin(r[0])
        return self.predicate(self.margin(r[0]), self.strict)


class _Unary(_Node):
    def __init__(self, function: Callable[[Any], Any], arg: int, delay: int) -> None:
        self.function, self.arg, self.delay = function, arg, delay

    def step(self, r: Registers, n: Any) -> Any:
        return self.function(r[self.arg])


class _Binary(_Node):
    def __init__(self, function: Callable[[Any, Any], Any], a: int, b: int, delay: int) -> None:
        self.function, self.a, self.b, self.delay = function, a, b, delay

    def step(self, r: Registers, n: Any) -> Any:
        return self.function(r[self.a], r[self.b])


def _line(length: int, fill: Any) -> deque[Any]:
    """A delay line that always holds ``length`` values (the oldest is read)."""
    return deque([fill] * length, maxlen=length)


class _Delay(_Node):
    """The operand's value ``lag`` updates ago."""

    _STATE = ("line",)

    def __init__(self, arg: int, lag: int, delay: int, fill: Any) -> None:
        self.arg, self.lag, self.delay, self.fill = arg, lag, delay, fill
        self.line = _line(lag + 1, fill)

    def step(self, r: Registers, n: Any) -> Any:
        line = self.line
        line.append(r[self.arg])
        return line[0]

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.line = _line(self.lag + 1, self.fill)


class _Previous(_Node):
    """``prev`` / ``s_prev``: the operand at t − 1, or ⊤ / ⊥ at the trace's first step."""

    _STATE = ("last",)

    def __init__(self, kernel: Kernel, arg: int, lag: int, delay: int, fill: Any) -> None:
        self.kernel, self.arg, self.lag, self.delay, self.fill = kernel, arg, lag, delay, fill
        self.last = fill

    def step(self, r: Registers, n: Any) -> Any:
        value = r[self.arg]
        if self.lag:
            value, self.last = self.last, value
        kernel = self.kernel
        if not kernel.scalar and kernel.least >= self.delay + 2:  # no env at its first step
            return value
        return kernel.where(n - self.delay >= 2, value, self.fill)

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.last = self.fill


class _FutureWindow(_Node):
    """G or F over ``[t + a, t + b]``: the operand's last ``width`` values."""

    _STATE = ("window",)

    def __init__(self, spec: WindowSpec, arg: int, width: int, delay: int) -> None:
        self.spec, self.arg, self.width, self.delay = spec, arg, width, delay
        self.window = TwoStacks(spec.identity)

    def step(self, r: Registers, n: Any) -> Any:
        spec, window = self.spec, self.window
        combine = spec.combine
        window.push(spec.lift(r[self.arg]), combine)
        if len(window) > self.width:
            window.pop(combine)
        return spec.finish(window.aggregate(combine), self.width)

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.window.clear()


def _steps_inside(t: Any, lo: int, hi: int | None) -> Any:
    """How many steps of the past window ``[t - hi, t - lo]`` lie in ``[0, t]``."""
    last = t - lo
    if hi is None:
        return np.maximum(last + 1, 0)
    return np.maximum(last - np.maximum(t - hi, 0) + 1, 0)


class _PastWindow(_Node):
    """H or O over ``[t - b, t - a]``, clipped to the trace (``b`` None: from its start)."""

    _STATE = ("line", "window", "total")
    line: deque[Any]
    window: TwoStacks
    total: Any

    def __init__(
        self,
        kernel: Kernel,
        spec: WindowSpec,
        arg: int,
        interval: tuple[int, int | None],
        arg_delay: int,
        delay: int,
        fill: Any,
    ) -> None:
        self.kernel, self.spec, self.arg = kernel, spec, arg
        self.lo, self.hi = interval
        self.arg_delay, self.delay, self.fill = arg_delay, delay, fill
        self.lag = delay + self.lo - arg_delay  # updates between the operand's value and t - a
        self.counted = spec.finish is not _same
        self.reset(None)

    def step(self, r: Registers, n: Any) -> Any:
        spec, kernel = self.spec, self.kernel
        value = r[self.arg]
        if self.lag:
            self.line.append(value)
            value = self.line[0]
        first = 1 + self.arg_delay + self.lag  # the update that brings the item of step 0
        if kernel.scalar or type(n) is int or kernel.least < first:
            item = kernel.lift_valid(spec, value, n >= first)
        else:  # every env past its first steps: no slot to blank
            item = spec.lift(value)
        combine = spec.combine
        if self.hi is None:
            self.total = aggregate = combine(self.total, item)
        else:
            window = self.window
            window.push(item, combine)
            if len(window) > self.hi - self.lo + 1:
                window.pop(combine)
            aggregate = window.aggregate(combine)
        count = _steps_inside(n - 1 - self.delay, self.lo, self.hi) if self.counted else None
        return spec.finish(aggregate, count)

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.line = _line(self.lag + 1, self.fill)
            self.window = TwoStacks(self.spec.identity)
            self.total = self.spec.identity
            return
        identity = self.spec.identity

        def forget(item: Any) -> Any:
            return self.kernel.reset_item(item, mask, identity)

        self.window.map_items(forget)
        self.total = forget(self.total)


def _future_compose(spec: UntilSpec) -> Callable[[Any, Any], Any]:
    oplus, otimes = spec.oplus, spec.otimes

    def compose(first: Any, second: Any) -> Any:  # first ∘ second: first is the earlier step
        return otimes(first[0], second[0]), oplus(first[1], otimes(first[0], second[1]))

    return compose


def _past_compose(spec: UntilSpec) -> Callable[[Any, Any], Any]:
    oplus, otimes = spec.oplus, spec.otimes

    def compose(older: Any, newer: Any) -> Any:  # newer ∘ older
        return otimes(newer[0], older[0]), oplus(newer[1], otimes(newer[0], older[1]))

    return compose


class _UntilMaps(_Node):
    """``φ U[a,b] ψ`` in a semiring: ``G[0,a-1] φ ⊗`` the fold of the maps
    ``y ↦ ψ(τ) ⊕ (φ(τ) ⊗ y)`` over τ in ``[t+a, t+b]``, applied to ⊥ (as the offline engine)."""

    _STATE = ("maps", "line", "factor")
    maps: TwoStacks
    line: deque[Any]
    factor: TwoStacks

    def __init__(
        self, kernel: Kernel, spec: UntilSpec, a: int, b: int, lo: int, hi: int, delay: int
    ) -> None:
        self.kernel, self.spec, self.a, self.b, self.lo, self.hi = kernel, spec, a, b, lo, hi
        self.delay = delay
        self.width = hi - lo + 1
        self.compose = _future_compose(spec)
        self.identity = (kernel.full(spec.top), kernel.full(spec.bottom))
        self.reset(None)

    def step(self, r: Registers, n: Any) -> Any:
        spec, compose, maps = self.spec, self.compose, self.maps
        phi = r[self.a]
        maps.push((phi, r[self.b]), compose)
        if len(maps) > self.width:
            maps.pop(compose)
        total = maps.aggregate(compose)[1]
        if self.lo:
            factor = spec.factor
            line = self.line
            line.append(phi)
            self.factor.push(factor.lift(line[0]), factor.combine)
            if len(self.factor) > self.lo:
                self.factor.pop(factor.combine)
            prefix = factor.finish(self.factor.aggregate(factor.combine), self.lo)
            total = spec.otimes(prefix, total)
        return spec.finish(total, self.width)

    def reset(self, mask: Any) -> None:
        if mask is None:
            self.maps = TwoStacks(self.identity)
            self.line = _line(self.width + 1, self.kernel.full(self.spec.top))
            self.factor = TwoStacks(self.spec.factor.identity)


class _SinceMaps(_Node):
    """``φ S[a,b] ψ`` in a semiring: ``H[0,a-1] φ ⊗`` the fold of the maps
    ``y ↦ ψ(τ) ⊕ (φ(τ) ⊗ y)`` over τ in ``[t-b, t-a]`` (newest outermost), applied to ⊥."""

    _STATE = ("phi_line", "psi_line", "maps", "total", "factor")
    phi_line: deque[Any]
    psi_line: deque[Any]
    maps: TwoStacks
    total: Any
    factor: TwoStacks

    def __init__(
        self,
        kernel: Kernel,
        spec: UntilSpec,
        operands: tuple[int, int],
        delays: tuple[int, int],
        interval: tuple[int, int | None],
        delay: int,
    ) -> None:
        self.kernel, self.spec = kernel, spec
        self.a, self.b = operands
        self.lo, self.hi = interval
        self.delay = delay
        self.phi_lag = delay - delays[0]  # φ(t) is this many updates old
        self.psi_lag = delay + self.lo - delays[1]  # ψ(t - lo)
        self.compose = _past_compose(spec)
        self.identity = (kernel.full(spec.top), kernel.full(spec.bottom))
        self.counted = spec.finish is not _same
        self.reset(None)

    def step(self, r: Registers, n: Any) -> Any:
        spec, kernel, compose = self.spec, self.kernel, self.compose
        phi_line, psi_line = self.phi_line, self.psi_line
        phi_line.append(r[self.a])
        psi_line.append(r[self.b])
        t = n - 1 - self.delay
        # the least advanced env's step
        earliest = t if type(t) is int else kernel.least - 1 - self.delay
        item: Any = (phi_line[0], psi_line[0])  # both at step t - lo
        if earliest < self.lo:
            if kernel.scalar:
                item = self.identity
            else:
                item = kernel.reset_item(item, ~np.asarray(t >= self.lo), self.identity)
        if self.hi is None:
            self.total = aggregate = compose(self.total, item)
        else:
            self.maps.push(item, compose)
            if len(self.maps) > self.hi - self.lo + 1:
                self.maps.pop(compose)
            aggregate = self.maps.aggregate(compose)
        total = aggregate[1]
        if self.lo:
            factor = spec.factor
            phi = phi_line[len(phi_line) - 1 - self.phi_lag]
            lifted = kernel.lift_valid(factor, phi, t >= 0) if earliest < 0 else factor.lift(phi)
            self.factor.push(lifted, factor.combine)
            if len(self.factor) > self.lo:
                self.factor.pop(factor.combine)
            prefix = factor.finish(self.factor.aggregate(factor.combine), self.lo)
            total = spec.otimes(prefix, total)
        count = _steps_inside(t, self.lo, self.hi) if self.counted else None
        return spec.finish(total, count)

    def reset(self, mask: Any) -> None:
        spec, kernel = self.spec, self.kernel
        if mask is None:
            self.phi_line = _line(self.phi_lag + self.lo + 1, kernel.full(spec.top))
            self.psi_line = _line(self.psi_lag + 1, kernel.full(spec.bottom))
            self.maps = TwoStacks(self.identity)
            self.total = self.identity
            self.factor = TwoStacks(spec.factor.identity)
            return
        identity, factor_identity = self.identity, spec.factor.identity
        self.maps.map_items(lambda item: kernel.reset_item(item, mask, identity))
        self.total = kernel.reset_item(self.total, mask, identity)
        self.factor.map_items(lambda item: kernel.reset_item(item, mask, factor_identity))


class _UntilDirect(_Node):
    """Until in a semantics without a semiring's form: the algebra's own until on the window of
    the last ``hi + 1`` steps (exact, at a cost that grows with the window)."""

    _STATE = ("left", "right")
    left: deque[Any]
    right: deque[Any]

    def __init__(
        self, kernel: Kernel, a: int, b: int, interval: tuple[int, int], delay: int
    ) -> None:
        self.kernel, self.a, self.b = kernel, a, b
        self.lo, self.hi = interval
        self.delay = delay
        self.reset(None)

    def step(self, r: Registers, n: Any) -> Any:
        self.left.append(r[self.a])
        self.right.append(r[self.b])
        left = np.stack(self.left, axis=-1)
        right = np.stack(self.right, axis=-1)
        return self.kernel.algebra.until(left, right, self.lo, self.hi)[..., 0]

    def reset(self, mask: Any) -> None:
        if mask is None:
            fill = self.kernel.full(self.kernel.algebra.top)
            self.left = _line(self.hi + 1, fill)
            self.right = _line(self.hi + 1, fill)


class _Readout(_Node):
    def __init__(self, readout: Callable[[Any], Any], arg: int, delay: int) -> None:
        self.readout, self.arg, self.delay = readout, arg, delay

    def step(self, r: Registers, n: Any) -> Any:
        return self.readout(r[self.arg])


class Graph:
    """A compiled monitor: nodes in update order, the root's register and delay.

    Attributes:
        nodes: every node, operands before the nodes that read them.
        root: the register of the formula's value.
        delay: the root's delay in steps.
        signals: the signal names read, in order (the input tuple's order).
        vectors: the names of the vector signals.
    """

    def __init__(
        self,
        nodes: list[_Node],
        root: int,
        delay: int,
        signals: tuple[str, ...],
        vectors: frozenset[str],
    ) -> None:
        self.nodes, self.root, self.delay = nodes, root, delay
        self.signals, self.vectors = signals, vectors
        self.kernel: Any = None  # set by build()
        self.blank = [None] * len(nodes)  # the registers of one update, before it
        # Nodes that read only the sample run first, so that an error there (a division by
        # zero) leaves every window as it was.
        self.pure: list[tuple[int, _Node]] = []
        self.stateful: list[tuple[int, _Node]] = []
        for index, node in enumerate(nodes, start=1):
            pure = isinstance(node, _Predicate | _Constant)
            (self.pure if pure else self.stateful).append((index, node))

    def state(self) -> list[dict[str, Any]]:
        """What a checkpoint holds of each node."""
        return [{name: getattr(node, name) for name in node._STATE} for node in self.nodes]

    def restore(self, state: list[dict[str, Any]]) -> None:
        """Put back what :meth:`state` returned (from a graph compiled the same way)."""
        for node, values in zip(self.nodes, state, strict=True):
            for name, value in values.items():
                setattr(node, name, value)

    def reset(self, mask: Any) -> None:
        """Forget the envs in ``mask`` (every env where None)."""
        for node in self.nodes:
            node.reset(mask)


def _rewrite(node: Rise | Fall) -> Formula:
    # as the base algebra defines them: rise φ = φ ∧ ¬(s_prev φ), fall φ = ¬φ ∧ (prev φ)
    if isinstance(node, Rise):
        return And(node.arg, Not(Previous(node.arg, strong=True)))
    return And(Not(node.arg), Previous(node.arg, strong=False))


class _Builder:
    def __init__(
        self,
        kernel: Kernel,
        dt: float,
        signals: tuple[str, ...],
        vectors: frozenset[str],
    ) -> None:
        self.kernel, self.dt = kernel, dt
        self.signals, self.vectors = signals, vectors
        self.nodes: list[_Node] = []
        self.entries: dict[Formula, tuple[int, int]] = {}  # formula -> (register, delay)
        self.delayed: dict[tuple[int, int], int] = {}
        self.fill = kernel.full(kernel.algebra.top)

    def add(self, node: _Node) -> int:
        self.nodes.append(node)
        return len(self.nodes)

    def aligned(self, entry: tuple[int, int], delay: int) -> int:
        register, own = entry
        if own == delay:
            return register
        key = (register, delay - own)
        if key not in self.delayed:
            self.delayed[key] = self.add(_Delay(register, delay - own, delay, self.fill))
        return self.delayed[key]

    def build(self, formula: Formula) -> Graph:
        stack: list[Formula] = [formula]
        while stack:
            node = stack[-1]
            if node in self.entries:
                stack.pop()
                continue
            if isinstance(node, Rise | Fall):
                rewritten = _rewrite(node)
                if rewritten in self.entries:
                    self.entries[node] = self.entries[rewritten]
                    stack.pop()
                else:
                    stack.append(rewritten)
                continue
            pending = [c for c in node.children() if c not in self.entries]
            if pending:
                stack.extend(reversed(pending))
                continue
            stack.pop()
            self.entries[node] = self.compile(node)
        register, delay = self.entries[formula]
        algebra = self.kernel.algebra
        if not _inherits(algebra, "readout"):
            register = self.add(_Readout(algebra.readout, register, delay))
        return Graph(self.nodes, register, delay, self.signals, self.vectors)

    def steps(self, node: Formula) -> tuple[int, int | None]:
        return node.interval.steps(self.dt)  # type: ignore[attr-defined, no-any-return]

    def compile(self, node: Formula) -> tuple[int, int]:
        kernel, entries = self.kernel, self.entries
        algebra = kernel.algebra
        if isinstance(node, Predicate):
            return self.predicate(node), 0
        if isinstance(node, Truth):
            return self.add(
                _Constant(kernel.full(algebra.top if node.value else algebra.bottom))
            ), 0
        if isinstance(node, Not):
            register, delay = entries[node.arg]
            return self.add(_Unary(kernel.negation, register, delay)), delay
        if isinstance(node, And | Or | Implies | Iff | Xor):
            left, right = entries[node.left], entries[node.right]
            delay = max(left[1], right[1])
            function = {
                And: kernel.conjunction,
                Or: kernel.disjunction,
                Implies: kernel.implication,
                Iff: kernel.equivalence,
                Xor: kernel.exclusive_or,
            }[type(node)]
            a, b = self.aligned(left, delay), self.aligned(right, delay)
            return self.add(_Binary(function, a, b, delay)), delay
        if isinstance(node, Next):
            register, delay = entries[node.arg]
            return register, delay + 1
        if isinstance(node, Previous):
            register, own = entries[node.arg]
            delay = max(0, own - 1)
            fill = kernel.full(algebra.bottom if node.strong else algebra.top)
            lag = delay - own + 1
            return self.add(_Previous(kernel, register, lag, delay, fill)), delay
        if isinstance(node, Always | Eventually):
            register, own = entries[node.arg]
            lo, hi = self.steps(node)
            assert hi is not None  # the monitor refuses unbounded future operators
            spec = kernel.window("always" if isinstance(node, Always) else "eventually")
            delay = own + hi
            return self.add(_FutureWindow(spec, register, hi - lo + 1, delay)), delay
        if isinstance(node, Historically | Once):
            register, own = entries[node.arg]
            lo, hi = self.steps(node)
            spec = kernel.window("always" if isinstance(node, Historically) else "eventually")
            delay = max(0, own - lo)
            return (
                self.add(_PastWindow(kernel, spec, register, (lo, hi), own, delay, self.fill)),
                delay,
            )
        if isinstance(node, Until):
            left, right = entries[node.left], entries[node.right]
            lo, hi = self.steps(node)
            assert hi is not None
            aligned = max(left[1], right[1])
            a, b = self.aligned(left, aligned), self.aligned(right, aligned)
            maps = kernel.until_spec(past=False)
            delay = aligned + hi
            if maps is None:
                return self.add(_UntilDirect(kernel, a, b, (lo, hi), delay)), delay
            return self.add(_UntilMaps(kernel, maps, a, b, lo, hi, delay)), delay
        if isinstance(node, Since):
            (a, da), (b, db) = entries[node.left], entries[node.right]
            lo, hi = self.steps(node)
            past_maps = kernel.until_spec(past=True)
            assert past_maps is not None
            delay = max(0, da, db - lo)
            node_ = _SinceMaps(kernel, past_maps, (a, b), (da, db), (lo, hi), delay)
            return self.add(node_), delay
        raise FormulaError(f"the monitor cannot evaluate {type(node).__name__} node {node}")

    # -- predicates ---------------------------------------------------------------------------
    def predicate(self, node: Predicate) -> int:
        kernel = self.kernel
        algebra = kernel.algebra
        left = self.expression(node.left)
        right = self.expression(node.right)
        strict = node.op in ("<", ">", "!==")
        scalar = kernel.scalar
        if node.op in ("<", "<="):
            margin = _binary(operator.sub, right, left)
        elif node.op in (">", ">="):
            margin = _binary(operator.sub, left, right)
        elif node.op == "==":
            absolute = abs if scalar else np.abs
            margin = _compose(lambda v: -absolute(v), _binary(operator.sub, left, right))
        else:
            absolute = abs if scalar else np.abs
            margin = _compose(absolute, _binary(operator.sub, left, right))
        plain = algebra.predicate_is_margin and node.op not in ("==", "!==")
        predicate = None if plain else algebra.predicate
        if not _reads_signals(node):
            value = margin(())
            constant = kernel.full(value)
            return self.add(_Constant(constant if plain else algebra.predicate(constant, strict)))
        return self.add(_Predicate(margin, predicate, strict, node))

    def expression(self, expr: Expr) -> Callable[[Any], Any]:
        """A function of the input tuple giving ``expr``'s value at the current step."""
        if isinstance(expr, Signal):
            return operator.itemgetter(self.signals.index(expr.name))
        if isinstance(expr, Constant):
            value = expr.value
            return lambda x: value
        if isinstance(expr, Neg):
            inner = self.expression(expr.arg)
            return lambda x: -inner(x)
        if isinstance(expr, BinOp):
            return self.binop(expr)
        if isinstance(expr, Function):
            return self.function(expr)
        if isinstance(expr, Component):
            return self.component(expr)
        raise FormulaError(f"the monitor cannot evaluate {type(expr).__name__} node {expr}")

    def is_vector(self, expr: Expr) -> bool:
        if isinstance(expr, Signal):
            return expr.name in self.vectors
        if is_scalarising(expr) or isinstance(expr, Constant):
            return False
        return any(self.is_vector(c) for c in expr._child_nodes() if isinstance(c, Expr))

    def binop(self, expr: BinOp) -> Callable[[Any], Any]:
        left, right = self.expression(expr.left), self.expression(expr.right)
        if expr.op in ("+", "-", "*"):
            op = {"+": operator.add, "-": operator.sub, "*": operator.mul}[expr.op]
            return _binary(op, left, right)
        ufunc = np.divide if expr.op == "/" else np.float_power
        scalar = self.kernel.scalar and not self.is_vector(expr)

        def checked(x: Any) -> Any:
            with np.errstate(all="ignore"):
                out = ufunc(left(x), right(x))
            if not np.isfinite(out).all():
                raise NotFinite(expr, out)
            return float(out) if scalar else out

        return checked

    def function(self, expr: Function) -> Callable[[Any], Any]:
        inner = self.expression(expr.arg)
        scalar = self.kernel.scalar
        if expr.name == "norm":
            if not self.is_vector(expr.arg):
                raise FormulaError(
                    f"norm() takes a vector expression, but '{expr.arg}' in '{expr}' is a scalar"
                )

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

    def component(self, expr: Component) -> Callable[[Any], Any]:
        if not self.is_vector(expr.arg):
            raise FormulaError(
                f"'{expr}' takes a component of '{expr.arg}', which is not a vector expression"
            )
        inner, index = self.expression(expr.arg), expr.index
        scalar = self.kernel.scalar

        def component(x: Any) -> Any:
            v = inner(x)
            if index >= v.shape[-1]:
                raise SignalShapeError(
                    f"'{expr}' takes component {index} of a vector with {v.shape[-1]} components"
                )
            return float(v[..., index]) if scalar else v[..., index]

        return component


def _binary(
    op: Callable[[Any, Any], Any], left: Callable[[Any], Any], right: Callable[[Any], Any]
) -> Callable[[Any], Any]:
    return lambda x: op(left(x), right(x))


def _compose(outer: Callable[[Any], Any], inner: Callable[[Any], Any]) -> Callable[[Any], Any]:
    return lambda x: outer(inner(x))


def _reads_signals(node: Predicate) -> bool:
    stack: list[Any] = [node]
    while stack:
        item = stack.pop()
        if isinstance(item, Signal):
            return True
        stack.extend(item._child_nodes())
    return False


def build(
    formula: Formula,
    kernel: Kernel,
    dt: float,
    signals: Iterable[str],
    vectors: frozenset[str],
) -> Graph:
    """Compile ``formula`` into a :class:`Graph` computing ``kernel``'s semantics.

    Raises:
        SemanticsError: an operator of the formula has no streaming form in this semantics.
    """
    graph = _Builder(kernel, dt, tuple(signals), vectors).build(formula)
    graph.kernel = kernel
    return graph
