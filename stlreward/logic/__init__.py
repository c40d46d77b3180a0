"""The logic: STL formulas as immutable values, the Python DSL, and the text parser.

Nothing here knows how formulas are evaluated (see :mod:`stlreward.semantics`) or used for
rewards (see :mod:`stlreward.shaping`).
"""

from stlreward.logic.ast import (
    FALSE,
    TRUE,
    Always,
    And,
    BinOp,
    Component,
    Constant,
    Eventually,
    Expr,
    Formula,
    Function,
    Implies,
    Interval,
    Neg,
    Not,
    Or,
    Predicate,
    Signal,
    Truth,
    Until,
)
from stlreward.logic.parser import parse
from stlreward.logic.sugar import F, G, U, always, eventually, norm, signal, signals, until

__all__ = [
    "Always",
    "And",
    "BinOp",
    "Component",
    "Constant",
    "Eventually",
    "Expr",
    "FALSE",
    "F",
    "Formula",
    "Function",
    "G",
    "Implies",
    "Interval",
    "Neg",
    "Not",
    "Or",
    "Predicate",
    "Signal",
    "TRUE",
    "Truth",
    "U",
    "Until",
    "always",
    "eventually",
    "norm",
    "parse",
    "signal",
    "signals",
    "until",
]
