"""The compiled update of one env under classical robustness: one generated function per monitor.

The general path (:class:`~stlreward.monitor._graph.Graph`) calls a method per node per update,
looks up attributes, builds a list of registers and pushes through :class:`TwoStacks`; for a
formula of a few nodes that overhead is most of the update. Here the graph is turned, once per
monitor, into the source of one Python function whose body is the nodes in update order: values
in local variables, state in closure cells, the sample read and checked once, and each window of
G, F, H or O a monotone deque inlined (the window's minimum or maximum at its front).

It computes what the general path computes, bit for bit: min and max pick one of their operands,
and the deque keeps, among equal values, the oldest, as the two stacks do (``min(a, b)`` returns
``a`` unless ``b < a``; ``0.0`` and ``-0.0`` are equal, so the same one of them comes out). Nodes
with no inline form here (until, since, ``==``, ``/``, functions) stay the general nodes, called
from the generated body with their operands in a register list, their state in the node.

A generated function does not pickle: a checkpoint holds :meth:`Compiled.state` (plain lists and
floats) and the monitor rebuilds the function from its formula on load.
"""

from __future__ import annotations

import math
import operator
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any

from stlreward.logic import BinOp, Constant, Expr, Function, Neg, Signal
from stlreward.monitor._expressions import NotFinite
from stlreward.monitor._graph import Graph
from stlreward.monitor._kernels import _same, _same_value, _scalar_implication
from stlreward.monitor._nodes import (
    _Binary,
    _Constant,
    _Delay,
    _FutureWindow,
    _Node,
    _PastWindow,
    _Predicate,
    _Previous,
    _Unary,
)

__all__ = ["Compiled"]

Reader = Callable[[Mapping[str, Any], int], tuple[float, ...]]
Number = Callable[[Any, str, int], float]
Failure = Callable[[NotFinite, int], Exception]


class Compiled:
    """The update, reset and checkpoint of one env's monitor, generated from ``graph``.

    Args:
        graph: a graph built on floats (classical robustness, scalar signals only).
        read: ``read(sample, step)``: the general reader (the floats of the signals, or the
            package's error naming the signal and the step); the generated code calls it only
            for a sample it cannot take as it is.
        number: ``number(value, name, step)``: one signal's value as a float (or the error).
        failure: ``failure(error, step)``: the error to raise for an expression that is not
            finite.

    Attributes:
        update: ``update(sample) -> float``, the monitor's update.
        source: the generated source (for debugging and the tests).
    """

    def __init__(self, graph: Graph, read: Reader, number: Number, failure: Failure) -> None:
        self.graph = graph
        self.source, namespace = _Generator(graph).generate()
        factory = _factory(self.source)
        functions = factory(read=read, number=number, failure=failure, **namespace)
        self.update: Callable[[Mapping[str, Any]], float]
        self._reset: Callable[[], None]
        self._state: Callable[[], tuple[Any, ...]]
        self._restore: Callable[[tuple[Any, ...]], None]
        self._steps: Callable[[], int]
        self.update, self._reset, self._state, self._restore, self._steps = functions
        self._fallback = [node for node in graph.nodes if not _inline(node)]

    @property
    def steps(self) -> int:
        """Updates since the last reset."""
        return self._steps()

    def reset(self) -> None:
        """Start a new trace."""
        self._reset()
        for node in self._fallback:
            node.reset(None)

    def state(self) -> dict[str, Any]:
        """What a checkpoint holds: plain lists and numbers (no function)."""
        return {"inline": self._state(), "nodes": self.graph.state()}

    def restore(self, state: dict[str, Any]) -> None:
        """Put back what :meth:`state` returned (from a monitor of the same formula)."""
        self._restore(state["inline"])
        self.graph.restore(state["nodes"])


def compilable(graph: Graph) -> bool:
    """Whether the graph is on floats of scalar signals (the form this module generates)."""
    return not graph.vectors


def _factory(source: str) -> Callable[..., tuple[Any, ...]]:
    scope: dict[str, Any] = {}
    exec(compile(source, "<stlreward.monitor compiled update>", "exec"), scope)  # noqa: S102
    return scope["factory"]  # type: ignore[no-any-return]


_SIMPLE_OPS = {"+": "+", "-": "-", "*": "*"}


def _simple(expr: Expr) -> bool:
    """Whether ``expr`` is written inline exactly as the general path computes it on floats."""
    if isinstance(expr, Signal | Constant):
        return True
    if isinstance(expr, Neg):
        return _simple(expr.arg)
    if isinstance(expr, BinOp):
        return expr.op in _SIMPLE_OPS and _simple(expr.left) and _simple(expr.right)
    if isinstance(expr, Function):
        return expr.name == "abs" and _simple(expr.arg)
    return False


def _inline(node: _Node) -> bool:
    """Whether the generator writes ``node`` inline (else the general node runs)."""
    if isinstance(node, _Constant | _Unary | _Binary | _Delay | _Previous):
        return True
    if isinstance(node, _Predicate):
        source = node.source
        return (
            node.predicate is None
            and source is not None
            and source.op in ("<", "<=", ">", ">=")
            and _simple(source.left)
            and _simple(source.right)
        )
    if isinstance(node, _FutureWindow):
        spec = node.spec
        return spec.lift is _same_value and spec.finish is _same and spec.combine in (min, max)
    if isinstance(node, _PastWindow):
        spec = node.spec
        return spec.lift is _same_value and spec.finish is _same and spec.combine in (min, max)
    return False


def _operands(node: _Node) -> tuple[int, ...]:
    """The registers a general node reads (0: the tuple of the sample's values)."""
    if isinstance(node, _Predicate):
        return (0,)
    if isinstance(node, _Constant):
        return ()
    args = tuple(getattr(node, name) for name in ("arg", "a", "b") if hasattr(node, name))
    return args


class _Generator:
    """Writes the factory: closure state, then ``update``, ``reset``, ``state``, ``restore``."""

    def __init__(self, graph: Graph) -> None:
        self.graph = graph
        self.names: dict[str, Any] = {}  # closure constants: name -> object
        self.cells: list[tuple[str, str]] = []  # nonlocal floats: (name, initial value's name)
        self.deques: list[tuple[str, str | None, int]] = []  # (name, fill's name, length)
        self.body: list[str] = []

    def constant(self, value: Any, hint: str) -> str:
        name = f"{hint}{len(self.names)}"
        self.names[name] = value
        return name

    def generate(self) -> tuple[str, dict[str, Any]]:
        graph = self.graph
        signals = graph.signals
        body = self.body
        sig = [f"s{k}" for k in range(len(signals))]
        # The sample, read once: a float of each signal, checked finite (x - x is 0 for a
        # finite float, NaN otherwise); anything else goes through the general reader, which
        # converts it or raises the error naming the signal and the step.
        if signals:
            reads = "; ".join(
                f"{s} = sample[{name!r}]" for s, name in zip(sig, signals, strict=True)
            )
            again = f"{', '.join(sig)}, = read(sample, n)"
            body += ["try:", f"    {reads}", "except Exception:", f"    {again}", "else:"]
            for s, name in zip(sig, signals, strict=True):
                body.append(f"    if type({s}) is not float: {s} = number({s}, {name!r}, n)")
            finite = " or ".join(f"{s} - {s} != 0.0" for s in sig)
            body.append(f"    if {finite}: {again}")
        body.append("m = n + 1")
        # Nodes that read only the sample first, so that an expression that is not finite
        # raises before any window changes (as the general path does).
        pure = list(graph.pure)
        general = [index for index, node in pure if not _inline(node)]
        if general:  # a general predicate reads the sample's tuple and may raise NotFinite
            body += ["try:", f"    r[0] = ({''.join(s + ', ' for s in sig)})"]
        for index, node in pure:
            indent = "    " if general else ""
            body.extend(indent + line for line in self.node(index, node, sig))
        if general:
            body += ["except NotFinite as error:", "    raise failure(error, n) from None"]
        for index, node in graph.stateful:
            body.extend(self.node(index, node, sig))
        body.append("n = m")
        root = f"v{graph.root}"
        if not _inline(graph.nodes[graph.root - 1]):
            root = f"float({root})"
        nan = self.constant(math.nan, "NAN")
        body.append(f"return {nan} if m <= {graph.delay} else {root}")
        return self.source(), self.names

    # -- nodes --------------------------------------------------------------------------------
    def node(self, i: int, node: _Node, sig: list[str]) -> list[str]:
        out = f"v{i}"
        if not _inline(node):
            handle = self.constant(node, "NODE")
            lines = [f"r[{k}] = v{k}" for k in _operands(node) if k]
            return [*lines, f"{out} = {handle}.step(r, m)"]
        if isinstance(node, _Constant):
            return [f"{out} = {self.constant(node.value, 'C')}"]
        if isinstance(node, _Predicate):
            source = node.source
            assert source is not None
            left, right = self.expr(source.left, sig), self.expr(source.right, sig)
            if source.op in ("<", "<="):
                return [f"{out} = {right} - {left}"]
            return [f"{out} = {left} - {right}"]
        if isinstance(node, _Unary | _Binary):
            return self.connective(out, node)
        if isinstance(node, _Delay):
            line = self.line(i, node.fill, node.lag + 1)
            return [f"{line}.append(v{node.arg})", f"{out} = {line}[0]"]
        if isinstance(node, _Previous):
            fill = self.constant(node.fill, "C")
            value = f"v{node.arg}"
            lines = []
            if node.lag:
                last = f"p{i}"
                self.cells.append((last, fill))
                lines += [f"{out} = {last}", f"{last} = {value}"]
                value = out
            # kernel.where(n - delay >= 2, value, fill)
            return [*lines, f"{out} = {value} if m >= {node.delay + 2} else {fill}"]
        if isinstance(node, _FutureWindow):
            return self.window(i, node.spec.combine is min, f"v{node.arg}", node.width, 1)
        assert isinstance(node, _PastWindow)
        return self.past(i, node)

    def connective(self, out: str, node: _Unary | _Binary) -> list[str]:
        """¬, ∧, ∨, → on floats inline; any other connective's function called."""
        if isinstance(node, _Unary):
            if node.function is operator.neg:
                return [f"{out} = -v{node.arg}"]
            return [f"{out} = {self.constant(node.function, 'F')}(v{node.arg})"]
        a, b = f"v{node.a}", f"v{node.b}"
        # exactly min's and max's choice: the first operand unless the second is strictly
        # less (greater)
        if node.function is min:
            return [f"{out} = {b} if {b} < {a} else {a}"]
        if node.function is max:
            return [f"{out} = {b} if {b} > {a} else {a}"]
        if node.function is _scalar_implication:
            return [f"{out} = -{a}", f"{out} = {b} if {b} > {out} else {out}"]
        return [f"{out} = {self.constant(node.function, 'F')}({a}, {b})"]

    def past(self, i: int, node: _PastWindow) -> list[str]:
        """H or O: the operand delayed to t - a, lifted to the identity before the trace."""
        out = f"v{i}"
        lines = []
        value = f"v{node.arg}"
        if node.lag:
            line = self.line(i, node.fill, node.lag + 1)
            lines += [f"{line}.append({value})", f"w{i} = {line}[0]"]
            value = f"w{i}"
        first = 1 + node.arg_delay + node.lag  # the update that brings the item of step 0
        conjunctive = node.spec.combine is min
        if node.hi is None:
            total = f"t{i}"
            self.cells.append((total, self.constant(node.spec.identity, "C")))
            better = "<" if conjunctive else ">"
            update = f"{total} = {value} if {value} {better} {total} else {total}"
            if first > 1:
                update = f"if m >= {first}: {update}"
            return [*lines, update, f"{out} = {total}"]
        width = node.hi - node.lo + 1
        return lines + self.window(i, conjunctive, value, width, first, node.spec.identity)

    def window(
        self, i: int, conjunctive: bool, value: str, width: int, first: int, identity: Any = None
    ) -> list[str]:
        """A monotone deque of the last ``width`` updates' values (from update ``first`` on):
        values ``d``, the updates that brought them ``u``; the front is the oldest of the
        window's least (greatest) values, which is what the two stacks' min (max) returns."""
        d, u = f"d{i}", f"u{i}"
        self.deques += [(d, None, 0), (u, None, 0)]
        worse = ">" if conjunctive else "<"
        push = [
            f"while {d} and {d}[-1] {worse} {value}:",
            f"    {d}.pop(); {u}.pop()",
            f"{d}.append({value}); {u}.append(m)",
        ]
        if first > 1:
            push = [f"if m >= {first}:", *("    " + line for line in push)]
        # one update ages the window by one step, so at most one item leaves it
        expire = [f"if {u} and {u}[0] <= m - {width}:", f"    {d}.popleft(); {u}.popleft()"]
        if first > 1:  # no item yet in the first updates: the identity
            read = f"v{i} = {d}[0] if {d} else {self.constant(identity, 'C')}"
        else:  # the item just pushed keeps the window non-empty
            read = f"v{i} = {d}[0]"
            expire[0] = f"if {u}[0] <= m - {width}:"
        return [*push, *expire, read]

    def line(self, i: int, fill: Any, length: int) -> str:
        name = f"l{i}"
        self.deques.append((name, self.constant(fill, "C"), length))
        return name

    def expr(self, expr: Expr, sig: list[str]) -> str:
        """``expr`` on floats, operand for operand as the general path's closures compute it."""
        if isinstance(expr, Signal):
            return sig[self.graph.signals.index(expr.name)]
        if isinstance(expr, Constant):
            return self.constant(expr.value, "C")
        if isinstance(expr, Neg):
            return f"(-{self.expr(expr.arg, sig)})"
        if isinstance(expr, BinOp):
            op = _SIMPLE_OPS[expr.op]
            return f"({self.expr(expr.left, sig)} {op} {self.expr(expr.right, sig)})"
        assert isinstance(expr, Function)
        assert expr.name == "abs"
        return f"abs({self.expr(expr.arg, sig)})"

    # -- the factory's source -----------------------------------------------------------------
    def source(self) -> str:
        cells = [name for name, _ in self.cells]
        nonlocal_ = "nonlocal " + ", ".join(["n", *cells])
        deques = [name for name, _, _ in self.deques]
        params = ", ".join(["read", "number", "failure", "NotFinite", "deque", *self.names])
        self.names["NotFinite"] = NotFinite
        self.names["deque"] = deque
        lines = [f"def factory(*, {params}):", "    n = 0"]
        lines += [f"    {name} = {initial}" for name, initial in self.cells]
        lines.append(f"    r = [None] * {len(self.graph.nodes) + 1}")
        for name, fill, length in self.deques:
            if fill is None:
                lines.append(f"    {name} = deque()")
            else:
                lines.append(f"    {name} = deque([{fill}] * {length}, maxlen={length})")
        lines += ["    def update(sample):", f"        {nonlocal_}"]
        lines += ["        " + line for line in self.body]
        # reset: every deque emptied (or refilled), every cell to its initial value
        lines += ["    def reset():", f"        {nonlocal_}", "        n = 0"]
        lines += [f"        {name} = {initial}" for name, initial in self.cells]
        for name, fill, length in self.deques:
            lines.append(f"        {name}.clear()")
            if fill is not None:
                lines.append(f"        {name}.extend([{fill}] * {length})")
        state = ", ".join(["n", *cells, *(f"list({d})" for d in deques)])
        lines += ["    def state():", f"        return ({state},)"]
        lines += ["    def restore(saved):", f"        {nonlocal_}"]
        lines.append(f"        ({', '.join(['n', *cells])},) = saved[:{1 + len(cells)}]")
        for k, name in enumerate(deques, start=1 + len(cells)):
            lines += [f"        {name}.clear()", f"        {name}.extend(saved[{k}])"]
        lines += ["    def steps():", "        return n"]
        lines.append("    return update, reset, state, restore, steps")
        return "\n".join(lines) + "\n"
