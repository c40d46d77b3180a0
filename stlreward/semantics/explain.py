"""Why a robustness is what it is: the trace of every sub-formula, and which operand decided.

:func:`explain` runs the same compiled :class:`~stlreward.semantics.evaluate.Plan` as
:func:`~stlreward.semantics.evaluate.robustness`, in the same single pass, and keeps what the
plan computed on the way: the value of every sub-formula at every step. An
:class:`Explanation` hands those out by the sub-formula's text, by the sub-formula itself, or
by its position in the tree (a path of child indices from the root: ``()`` is the root,
``(0, 1)`` the second child of its first child). For every ``and`` and ``or`` it also says, at
each step, which operand decided the value (the *binding* operand) and what share of the steps
each operand decided.

An operand binds at a step where the connective's value equals that operand's value. Under
classical robustness (and any algebra whose ⊗ and ⊕ pick one of their operands, as min and max
do, cumulative robustness included where both parts come from one operand) some operand always
binds: the argmin of a conjunction, the argmax of a disjunction, the first on ties. Where the
operands combine into a value that is none of theirs — filtering's product ``a·b`` of two
values in (0, 1), smooth's log-sum-exp, AGM's means — no operand decides, and the binding is
−1 there: read the operands' own traces instead, which the explanation holds too.

Example:
    >>> import numpy as np, stlreward as sr
    >>> signals = {"x": np.array([0.1, 0.4, 0.9]), "y": np.array([0.5, 0.0, 0.3])}
    >>> why = sr.explain("(x < 0.5) and (y > 0.1)", signals)
    >>> [round(float(v), 2) for v in why["y > 0.1"]]
    [0.4, -0.1, 0.2]
    >>> why.operands(())
    ('x < 0.5', 'y > 0.1')
    >>> why.binding(()).tolist()            # x decides at steps 0 and 2, y at step 1
    [0, 1, 0]
    >>> {text: round(float(share), 3) for text, share in why.binding_share(()).items()}
    {'x < 0.5': 0.667, 'y > 0.1': 0.333}
"""

from __future__ import annotations

from collections.abc import ItemsView, Iterator, KeysView, Mapping, ValuesView
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import FormulaError, STLError
from stlreward.logic import And, Formula, Or, parse
from stlreward.logic.traversal import walk
from stlreward.semantics.algebra import Algebra, inherits
from stlreward.semantics.evaluate import Plan, compile_formula

__all__ = ["Explanation", "Path", "explain"]

Array = NDArray[np.float64]
Path = tuple[int, ...]
"""A sub-formula's position: the indices of :meth:`Formula.children` from the root down."""
Key = str | Path | Formula


def explain(
    formula: Formula | str,
    signals: Mapping[str, ArrayLike],
    semantics: str | Algebra = "classical",
    dt: float = 1.0,
) -> Explanation:
    """The robustness of ``formula`` and of each of its sub-formulas, at every step.

    Takes the arguments of :func:`~stlreward.semantics.evaluate.robustness` and evaluates the
    formula once, as it does; every sub-formula's trace is the one
    ``sr.robustness(sub, signals, semantics, dt)`` would give.

    Returns:
        An :class:`Explanation` (``explanation.robustness`` is the formula's own trace).

    Raises:
        The errors of :func:`~stlreward.semantics.evaluate.robustness`.

    Example:
        >>> import numpy as np, stlreward as sr
        >>> why = sr.explain("always[0:1](x > 0)", {"x": np.array([2.0, -1.0, 3.0])})
        >>> {text: trace.tolist() for text, trace in why.traces().items()}
        {'always[0:1](x > 0)': [-1.0, -1.0, 3.0], 'x > 0': [2.0, -1.0, 3.0]}
    """
    plan = compile_formula(formula, semantics, dt)
    return Explanation(plan, plan._run(signals))


class Explanation:
    """Every sub-formula's trace from one evaluation of a plan (built by :func:`explain`).

    A key names a sub-formula: its text (parsed, so spacing does not matter), the
    :class:`~stlreward.logic.Formula` itself, or its :data:`Path`. A sub-formula that occurs
    at several positions has one trace. Traces have the signals' shape ``(*batch, T)`` and are
    read-only views of what the evaluation computed.

    Attributes:
        formula: the explained formula.
        algebra: its semantics.
    """

    def __init__(self, plan: Plan, registers: list[Any]) -> None:
        self.formula: Formula = plan.formula
        self.algebra: Algebra = plan.algebra
        self._slots = plan._slots
        self._registers = registers
        # Semantics whose values are not one number per step (cumulative's pairs) read each
        # value out as the plan reads out its root.
        self._readout = None if inherits(plan.algebra, "readout") else plan.algebra.readout
        self._cache: dict[int, Array] = {}

    @property
    def robustness(self) -> Array:
        """The formula's own trace: what :func:`~stlreward.semantics.evaluate.robustness` gives."""
        return self[self.formula]

    def __getitem__(self, key: Key) -> Array:
        """The trace of the sub-formula ``key`` names, shape ``(*batch, T)``.

        Raises:
            FormulaError: ``key`` names no sub-formula.
            STLSyntaxError: a text key does not parse.
        """
        slot = self._slots[self.subformula(key)]
        if slot not in self._cache:
            value = self._registers[slot]
            trace = np.asarray(value if self._readout is None else self._readout(value))
            view = trace.view()
            view.flags.writeable = False  # registers are shared between equal sub-formulas
            self._cache[slot] = view
        return self._cache[slot]

    def __iter__(self) -> Iterator[str]:
        """The texts of the distinct sub-formulas, in pre-order (the root first), as the keys
        of a mapping: ``dict(explanation)`` is :meth:`traces`."""
        return iter(self._by_text)

    def __len__(self) -> int:
        return len(self._by_text)

    def __contains__(self, key: object) -> bool:
        try:
            self.subformula(key)  # type: ignore[arg-type]
        except STLError:
            return False
        return True

    def keys(self) -> KeysView[str]:
        """The texts of the distinct sub-formulas (what iteration gives)."""
        return self._by_text.keys()

    def items(self) -> ItemsView[str, Array]:
        """``(text, trace)`` of each distinct sub-formula: :meth:`traces`' items."""
        return self.traces().items()

    def values(self) -> ValuesView[Array]:
        """The trace of each distinct sub-formula, in the order of :meth:`keys`."""
        return self.traces().values()

    def subformula(self, key: Key) -> Formula:
        """The sub-formula ``key`` names.

        Raises:
            FormulaError: ``key`` names no sub-formula of :attr:`formula`.
        """
        if isinstance(key, tuple):
            node = self.formula
            for depth, index in enumerate(key):
                children = node.children()
                if not (isinstance(index, int) and 0 <= index < len(children)):
                    raise FormulaError(
                        f"path {key} leaves the formula at position {depth}: '{node}' has "
                        f"{len(children)} sub-formula(s)"
                    )
                node = children[index]
            return node
        node = parse(key) if isinstance(key, str) else key
        if not isinstance(node, Formula) or node not in self._slots:
            raise FormulaError(f"'{key}' is not a sub-formula of '{self.formula}'")
        return node

    def subformulas(self) -> list[tuple[Path, Formula]]:
        """Every position of the tree with its sub-formula, root first, in pre-order."""
        return list(self._positions)

    def traces(self) -> dict[str, Array]:
        """Text to trace of each distinct sub-formula, in pre-order (the root first)."""
        return {text: self[node] for text, node in self._by_text.items()}

    def operands(self, key: Key) -> tuple[str, ...]:
        """The texts of the operands of the ``and`` (or ``or``) that ``key`` names, flattened:
        ``a and b and c`` has the three operands a, b, c.

        Raises:
            FormulaError: ``key`` names no conjunction or disjunction.
        """
        return tuple(str(node) for node in _flattened(self._connective(key)))

    def binding(self, key: Key) -> NDArray[np.intp]:
        """At each step, the index in :meth:`operands` of the operand that decided the value of
        the ``and``/``or`` that ``key`` names; −1 where none did (the operands combine).

        Under classical robustness it is the argmin (``and``) or argmax (``or``) of the
        operands' traces, the first on ties. Shape ``(*batch, T)``.

        Raises:
            FormulaError: ``key`` names no conjunction or disjunction.
        """
        return self._binding(self._connective(key))

    def binding_share(self, key: Key) -> dict[str, NDArray[np.float64]]:
        """Per operand of :meth:`operands`, the share of the steps it decided, shape ``(*batch,)``
        (one share per trace of a batch). Steps where no operand decided count for none, so the
        shares sum to less than 1 where the operands combine; equal operands share one entry.

        Raises:
            FormulaError: ``key`` names no conjunction or disjunction.
        """
        node = self._connective(key)
        binding = self._binding(node)
        shares: dict[str, NDArray[np.float64]] = {}
        for index, operand in enumerate(_flattened(node)):
            share = np.mean(binding == index, axis=-1)
            text = str(operand)
            shares[text] = shares[text] + share if text in shares else share
        return shares

    def _connective(self, key: Key) -> And | Or:
        node = self.subformula(key)
        if not isinstance(node, And | Or):
            raise FormulaError(
                f"'{node}' is not a conjunction or disjunction: binding operands are those of "
                "'and' and 'or'"
            )
        return node

    def _binding(self, node: And | Or) -> NDArray[np.intp]:
        # Post-order over the chain of same-type connectives under `node` (a stack, not
        # recursion: a chain of thousands of `and` is a formula too). Each connective's flat
        # binding is its left part's, or its right part's shifted past the left operands.
        kind = type(node)
        order: list[And | Or] = []
        stack: list[And | Or] = [node]
        while stack:
            current = stack.pop()
            order.append(current)
            stack.extend(c for c in (current.left, current.right) if isinstance(c, kind))
        flat: dict[Formula, tuple[NDArray[np.intp], int]] = {}
        for current in reversed(order):
            value = self[current]
            (left, n_left), (right, n_right) = (
                flat[child] if isinstance(child, kind) else (np.zeros(value.shape, np.intp), 1)
                for child in (current.left, current.right)
            )
            chosen = np.where(
                (value == self[current.left]) & (left >= 0),
                left,
                np.where((value == self[current.right]) & (right >= 0), right + n_left, -1),
            )
            flat[current] = (chosen, n_left + n_right)
        return flat[node][0]

    @cached_property
    def _positions(self) -> list[tuple[Path, Formula]]:
        out: list[tuple[Path, Formula]] = []
        stack: list[tuple[Path, Formula]] = [((), self.formula)]
        while stack:
            path, node = stack.pop()
            out.append((path, node))
            children = node.children()
            stack.extend((path + (i,), children[i]) for i in reversed(range(len(children))))
        return out

    @cached_property
    def _by_text(self) -> dict[str, Formula]:
        return {str(node): node for node in walk(self.formula) if isinstance(node, Formula)}


def _flattened(node: And | Or) -> list[Formula]:
    """The operands of a chain of one connective, left to right (iteratively)."""
    out: list[Formula] = []
    stack: list[Formula] = [node]
    while stack:
        current = stack.pop()
        if isinstance(current, type(node)):
            stack.extend((current.right, current.left))
        else:
            out.append(current)
    return out
