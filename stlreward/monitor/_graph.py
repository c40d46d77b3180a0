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

The builder is a :class:`~stlreward.logic.traversal.FormulaVisitor`: one method per kind of
node makes its streaming node (:mod:`stlreward.monitor._nodes`), after those of its operands.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from stlreward.logic import (
    Always,
    And,
    Eventually,
    Fall,
    Formula,
    Historically,
    Iff,
    Implies,
    Next,
    Not,
    Once,
    Or,
    Predicate,
    Previous,
    Rise,
    Since,
    Truth,
    Until,
    Xor,
)
from stlreward.logic.traversal import children_first, dispatch, signals
from stlreward.monitor._expressions import Expressions
from stlreward.monitor._kernels import Kernel
from stlreward.monitor._nodes import (
    _Binary,
    _Constant,
    _Delay,
    _FutureWindow,
    _Node,
    _PastWindow,
    _Predicate,
    _Previous,
    _Readout,
    _SinceMaps,
    _Unary,
    _UntilDirect,
    _UntilMaps,
)
from stlreward.semantics.algebra import inherits

__all__ = ["Graph", "build"]

#: A sub-formula's node: its register and its delay.
Entry = tuple[int, int]
Binary = Callable[[Any, Any], Any]
#: An interval in steps: ``(lo, hi)``, ``hi`` None where unbounded.
Steps = tuple[int, int | None]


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
    """Turns each distinct sub-formula into a node (a
    :class:`~stlreward.logic.traversal.FormulaVisitor` giving each its register and delay)."""

    def __init__(
        self,
        kernel: Kernel,
        dt: float,
        signals: tuple[str, ...],
        vectors: frozenset[str],
    ) -> None:
        self.kernel, self.dt = kernel, dt
        self.signals, self.vectors = signals, vectors
        self.expressions = Expressions(signals, vectors, kernel.scalar)
        self.nodes: list[_Node] = []
        self.entries: dict[Formula, Entry] = {}
        self.delayed: dict[tuple[int, int], int] = {}
        self.fill = kernel.full(kernel.algebra.top)

    def add(self, node: _Node) -> int:
        self.nodes.append(node)
        return len(self.nodes)

    def aligned(self, entry: Entry, delay: int) -> int:
        register, own = entry
        if own == delay:
            return register
        key = (register, delay - own)
        if key not in self.delayed:
            self.delayed[key] = self.add(_Delay(register, delay - own, delay, self.fill))
        return self.delayed[key]

    def build(self, formula: Formula) -> Graph:
        for node in children_first(formula, _operands, self.entries.__contains__):
            self.entries[node] = dispatch(node, self)
        register, delay = self.entries[formula]
        algebra = self.kernel.algebra
        if not inherits(algebra, "readout"):
            register = self.add(_Readout(algebra.readout, register, delay))
        return Graph(self.nodes, register, delay, self.signals, self.vectors)

    def steps(self, node: Always | Eventually | Historically | Once | Until | Since) -> Steps:
        return node.interval.steps(self.dt)

    # -- one node per sub-formula, its operands' entries already made ---------------------------
    def visit_predicate(self, node: Predicate) -> Entry:
        kernel = self.kernel
        algebra = kernel.algebra
        margin = self.expressions.margin(node)
        strict = node.op in ("<", ">", "!==")
        plain = algebra.predicate_is_margin and node.op not in ("==", "!==")
        predicate = None if plain else algebra.predicate
        if not signals(node):
            constant = kernel.full(margin(()))
            value = constant if plain else algebra.predicate(constant, strict)
            return self.add(_Constant(value)), 0
        return self.add(_Predicate(margin, predicate, strict, node)), 0

    def visit_truth(self, node: Truth) -> Entry:
        algebra = self.kernel.algebra
        value = self.kernel.full(algebra.top if node.value else algebra.bottom)
        return self.add(_Constant(value)), 0

    def visit_not(self, node: Not) -> Entry:
        register, delay = self.entries[node.arg]
        return self.add(_Unary(self.kernel.negation, register, delay)), delay

    def visit_and(self, node: And) -> Entry:
        return self.connective(node, self.kernel.conjunction)

    def visit_or(self, node: Or) -> Entry:
        return self.connective(node, self.kernel.disjunction)

    def visit_implies(self, node: Implies) -> Entry:
        return self.connective(node, self.kernel.implication)

    def visit_iff(self, node: Iff) -> Entry:
        return self.connective(node, self.kernel.equivalence)

    def visit_xor(self, node: Xor) -> Entry:
        return self.connective(node, self.kernel.exclusive_or)

    def visit_rise(self, node: Rise) -> Entry:
        return self.entries[_rewrite(node)]

    def visit_fall(self, node: Fall) -> Entry:
        return self.entries[_rewrite(node)]

    def visit_next(self, node: Next) -> Entry:
        register, delay = self.entries[node.arg]
        return register, delay + 1

    def visit_previous(self, node: Previous) -> Entry:
        kernel, algebra = self.kernel, self.kernel.algebra
        register, own = self.entries[node.arg]
        delay = max(0, own - 1)
        fill = kernel.full(algebra.bottom if node.strong else algebra.top)
        lag = delay - own + 1
        return self.add(_Previous(kernel, register, lag, delay, fill)), delay

    def visit_always(self, node: Always) -> Entry:
        return self.future_window(node, "always")

    def visit_eventually(self, node: Eventually) -> Entry:
        return self.future_window(node, "eventually")

    def visit_historically(self, node: Historically) -> Entry:
        return self.past_window(node, "always")

    def visit_once(self, node: Once) -> Entry:
        return self.past_window(node, "eventually")

    def visit_until(self, node: Until) -> Entry:
        kernel = self.kernel
        left, right = self.entries[node.left], self.entries[node.right]
        lo, hi = self.steps(node)
        assert hi is not None  # the monitor refuses unbounded future operators
        aligned = max(left[1], right[1])
        a, b = self.aligned(left, aligned), self.aligned(right, aligned)
        maps = kernel.until_spec(past=False)
        delay = aligned + hi
        if maps is None:
            return self.add(_UntilDirect(kernel, a, b, (lo, hi), delay)), delay
        return self.add(_UntilMaps(kernel, maps, a, b, lo, hi, delay)), delay

    def visit_since(self, node: Since) -> Entry:
        kernel = self.kernel
        (a, da), (b, db) = self.entries[node.left], self.entries[node.right]
        lo, hi = self.steps(node)
        past_maps = kernel.until_spec(past=True)
        assert past_maps is not None
        delay = max(0, da, db - lo)
        since = _SinceMaps(kernel, past_maps, (a, b), (da, db), (lo, hi), delay)
        return self.add(since), delay

    def connective(self, node: And | Or | Implies | Iff | Xor, function: Binary) -> Entry:
        left, right = self.entries[node.left], self.entries[node.right]
        delay = max(left[1], right[1])
        a, b = self.aligned(left, delay), self.aligned(right, delay)
        return self.add(_Binary(function, a, b, delay)), delay

    def future_window(self, node: Always | Eventually, name: str) -> Entry:
        register, own = self.entries[node.arg]
        lo, hi = self.steps(node)
        assert hi is not None  # the monitor refuses unbounded future operators
        delay = own + hi
        return self.add(
            _FutureWindow(self.kernel.window(name), register, hi - lo + 1, delay)
        ), delay

    def past_window(self, node: Historically | Once, name: str) -> Entry:
        register, own = self.entries[node.arg]
        lo, hi = self.steps(node)
        spec = self.kernel.window(name)
        delay = max(0, own - lo)
        window = _PastWindow(self.kernel, spec, register, (lo, hi), own, delay, self.fill)
        return self.add(window), delay


def _operands(node: Formula) -> tuple[Formula, ...]:
    """The sub-formulas whose nodes ``node``'s node reads (rise and fall: their rewriting)."""
    return (_rewrite(node),) if isinstance(node, Rise | Fall) else node.children()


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
