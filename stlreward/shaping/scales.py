"""Predicate scales: make variables on different scales weigh alike in quantitative semantics.

The paper's conclusion names the drawback: "if different state variables operate on different
scales, they contribute disproportionately to the robustness computation". Declaring a range
per signal (``scales={"x": 2.4, "theta": 0.21}``, e.g. the bounds where the episode ends)
rewrites every predicate over a scaled signal by dividing both of its sides by that scale::

    abs(x) < 0.5      becomes   abs(x) / 2.4 < 0.2083...
    abs(theta) < 2 deg becomes  abs(theta) / 0.21 < 0.1662...

so a predicate's margin is measured in units of its signal's range. Dividing by a positive
number keeps every comparison's truth, so Boolean satisfaction, and the filtering semantics
(whose predicates are 0/1), are unchanged; classical and smooth robustness change.

The rule for a predicate: its scale is the declared scale of the signals it reads. Signals
with no declared scale do not vote (they are taken to be in the predicate's units already). A
predicate reading signals with *different* declared scales is an error: no single range
describes ``x + theta < 1``, and guessing one (the largest, a mean) would silently weigh it.
Declare one scale for such signals, or rewrite the predicate with explicit factors.

Example:
    >>> from stlreward import parse
    >>> from stlreward.shaping import scale_predicates
    >>> print(scale_predicates(parse("G(abs(x) < 0.5 and y > 1)"), {"x": 2.0}))
    always((abs(x) / 2 < 0.25) and (y > 1))
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

from stlreward.errors import FormulaError
from stlreward.logic import BinOp, Constant, Expr, Formula, Predicate
from stlreward.logic.traversal import map_predicates, signals

__all__ = ["scale_predicates"]


def scale_predicates(formula: Formula, scales: Mapping[str, float]) -> Formula:
    """``formula`` with each predicate divided by the declared scale of its signals.

    Args:
        formula: any formula.
        scales: signal name to a positive, finite scale (the signal's declared range).

    Returns:
        The rewritten formula (the same object where no predicate reads a scaled signal).

    Raises:
        FormulaError: a scale is not a positive finite number, names a signal the formula does
            not read, or one predicate reads signals with different scales.
    """
    checked = _checked_scales(scales)
    read = signals(formula)
    unknown = sorted(set(checked) - set(read))
    if unknown:
        reads = ", ".join(sorted(read))
        raise FormulaError(
            f"scales name signal {unknown[0]!r}, which the spec does not read (it reads: {reads})"
        )
    return map_predicates(formula, lambda predicate: _scaled_predicate(predicate, checked))


def _checked_scales(scales: Mapping[str, float]) -> dict[str, float]:
    if not isinstance(scales, Mapping):
        raise FormulaError(
            f"scales must map signal names to positive numbers, received {type(scales).__name__}"
        )
    checked: dict[str, float] = {}
    for name, scale in scales.items():
        if (
            isinstance(scale, bool)
            or not isinstance(scale, numbers.Real)
            or not (math.isfinite(scale) and scale > 0)
        ):
            raise FormulaError(
                f"the scale of signal {name!r} must be a positive, finite number, "
                f"received {scale!r}"
            )
        checked[str(name)] = float(scale)
    return checked


def _scaled_predicate(node: Predicate, scales: dict[str, float]) -> Predicate:
    used = {name: scales[name] for name in signals(node) if name in scales}
    distinct = set(used.values())
    if not distinct:
        return node
    if len(distinct) > 1:
        detail = ", ".join(f"{name}: {scale:g}" for name, scale in sorted(used.items()))
        raise FormulaError(
            f"the predicate '{node}' reads signals with different scales ({detail}); give them "
            "one scale, or write the predicate with explicit factors"
        )
    (scale,) = distinct
    return Predicate(_divided(node.left, scale), node.op, _divided(node.right, scale))


def _divided(side: Expr, scale: float) -> Expr:
    if isinstance(side, Constant):
        return Constant(side.value / scale)
    return BinOp("/", side, Constant(scale))
