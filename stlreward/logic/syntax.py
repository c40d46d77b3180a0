"""The words of the formula syntax, shared by the node classes, their printing and the parser.

A node prints as text in rtamt's syntax that :func:`stlreward.logic.parse` reads back to an equal
node: each node class says how it prints as a sequence of pieces (:data:`Piece`), which
:class:`~stlreward.logic.node.Node` puts together.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = [
    "ARITHMETIC_OPS",
    "COMPARISON_OPS",
    "FUNCTIONS",
    "KEYWORDS",
    "Piece",
    "format_number",
]

ARITHMETIC_OPS = ("+", "-", "*", "/", "pow")
COMPARISON_OPS = ("<", "<=", ">", ">=", "==", "!==")
#: Functions of one argument; ``norm`` maps a vector signal to its Euclidean norm.
FUNCTIONS = ("abs", "sqrt", "exp", "norm")
#: Words of the formula syntax; none of them can name a signal (the text could not say which
#: is meant). rtamt 0.4.10 reserves the same words, except ``norm``, ``true`` and ``false``.
KEYWORDS = frozenset(
    {
        "not",
        "and",
        "or",
        "implies",
        "iff",
        "xor",
        "always",
        "G",
        "eventually",
        "F",
        "until",
        "U",
        "unless",
        "W",
        "historically",
        "H",
        "once",
        "O",
        "since",
        "S",
        "next",
        "X",
        "s_next",
        "sX",
        "prev",
        "Y",
        "s_prev",
        "sY",
        "rise",
        "fall",
        "true",
        "false",
        "pow",
        *FUNCTIONS,
    }
)


def format_number(value: float) -> str:
    """Print a float so that parsing it gives the same float (``2`` rather than ``2.0``)."""
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


#: How a node prints: literal text, a child printed as is, or ``(child,)``: a child printed as
#: the operand of an infix operator (in parentheses unless it is atomic).
Piece = Any
