"""Parse STL specifications written as text.

Accepts rtamt's discrete-time syntax for the future fragment (``always``, ``eventually``,
``until``, ``and``, ``or``, ``not``, ``implies``, intervals ``[a:b]`` or ``[a,b]``, arithmetic,
``abs``/``sqrt``/``exp``/``pow``, comparisons) and the short forms of the literature (``G``, ``F``,
``U``, ``&``, ``|``, ``!``, ``->``, ``inf`` as an interval end), plus ``norm(v)``, components
``v[i]`` and the unit suffixes ``deg`` and ``deg/s`` (converted to radians).

Precedence, loosest first, as in rtamt 0.4.10 so that pasted specs keep their meaning:
``implies`` (left-associative), ``or``, ``and``, ``until`` (left-associative), the prefix
operators ``not``/``always``/``eventually``, comparisons, ``+ -``, ``* /``, unary minus.

The parser is hand-written (a Pratt parser, ~250 lines) rather than generated: it lets every
error name the column, what was expected and what was found, it needs no dependency, and the
whole grammar stays readable in one place. It never evaluates the text: a spec is data.

Example:
    >>> from stlreward.logic import parse
    >>> print(parse("G(F(abs(x_dot) < 0.01) & abs(x) < 0.5)"))
    always(eventually(abs(x_dot) < 0.01) and (abs(x) < 0.5))
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache
from typing import NoReturn

from stlreward.errors import FormulaError, IntervalError, STLSyntaxError
from stlreward.logic.ast import (
    And,
    BinOp,
    Component,
    Constant,
    Expr,
    Formula,
    Function,
    Implies,
    Interval,
    Node,
    Not,
    Or,
    Predicate,
    Signal,
    Truth,
)
from stlreward.logic.sugar import F, G, U

__all__ = ["parse"]

_TOKEN = re.compile(
    r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z_0-9]*)
  | (?P<op><=|>=|==|->|!==|!=|[-+*/()\[\],:<>!&|])
    """,
    re.VERBOSE,
)
# A unit suffix right after a number: `2 deg`, `5deg/s` (degrees and degrees per second).
_ANGLE_UNIT = re.compile(r"\s*deg(/s)?(?![A-Za-z_0-9])")
_TIME_UNITS = {"s": 1.0, "ms": 1e3, "us": 1e6, "ns": 1e9}

_PREFIX_TEMPORAL = {"always": G, "G": G, "eventually": F, "F": F}
_FUNCTIONS = {"abs", "sqrt", "exp", "norm"}
_KEYWORDS = {
    "true",
    "false",
    "not",
    "and",
    "or",
    "implies",
    "until",
    "U",
    "pow",
    *_PREFIX_TEMPORAL,
    *_FUNCTIONS,
}
_UNSUPPORTED = {
    "iff": "'iff' is not supported; write (a implies b) and (b implies a)",
    "xor": "'xor' is not supported; write (a and not b) or (b and not a)",
    "next": "'next' is not supported; use eventually[k:k] with k = one sampling period",
    "unless": "'unless' is not supported",
    "rise": "'rise' and 'fall' are not supported",
    "fall": "'rise' and 'fall' are not supported",
    "once": "past-time operators (once, historically, since, prev) are outside the future "
    "fragment that stlreward evaluates",
    "historically": "past-time operators (once, historically, since, prev) are outside the "
    "future fragment that stlreward evaluates",
    "since": "past-time operators (once, historically, since, prev) are outside the future "
    "fragment that stlreward evaluates",
    "prev": "past-time operators (once, historically, since, prev) are outside the future "
    "fragment that stlreward evaluates",
}

# Binding powers: a larger number binds tighter.
_INFIX = {
    "implies": 1, "->": 1,
    "or": 2, "|": 2,
    "and": 3, "&": 3,
    "until": 4, "U": 4,
    "<": 6, "<=": 6, ">": 6, ">=": 6, "==": 6,
    "+": 7, "-": 7,
    "*": 8, "/": 8,
    "[": 10,
}  # fmt: skip
_PREFIX_OPERAND_BP = 5  # the operand of not/always/eventually: tighter than until
_UNARY_MINUS_BP = 9
_CONNECTIVES = {"implies": Implies, "->": Implies, "or": Or, "|": Or, "and": And, "&": And}


@dataclass(frozen=True, slots=True)
class _Token:
    kind: str  # "number", "name", "op" or "end"
    text: str
    column: int  # 1-based
    value: float = 0.0


def _tokenize(text: str) -> list[_Token]:
    tokens: list[_Token] = []
    pos = 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        if match is None:
            raise STLSyntaxError(f"unexpected character {text[pos]!r}", text, pos + 1)
        kind = match.lastgroup or ""
        if kind == "number":
            value = float(match.group())
            unit = _ANGLE_UNIT.match(text, match.end())
            end = match.end()
            if unit is not None:
                value = math.radians(value)
                end = unit.end()
            tokens.append(_Token("number", text[pos:end], pos + 1, value))
            pos = end
            continue
        if kind != "space":
            tokens.append(_Token(kind, match.group(), pos + 1))
        pos = match.end()
    tokens.append(_Token("end", "", len(text) + 1))
    return tokens


def _describe(token: _Token) -> str:
    return "the end of the formula" if token.kind == "end" else repr(token.text)


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = _tokenize(text)
        self.index = 0

    # -- token helpers -------------------------------------------------------------------------
    @property
    def peek(self) -> _Token:
        return self.tokens[self.index]

    def advance(self) -> _Token:
        token = self.tokens[self.index]
        self.index += 1
        return token

    def fail(self, reason: str, token: _Token | None = None) -> NoReturn:
        token = token or self.peek
        raise STLSyntaxError(reason, self.text, token.column)

    def expect(self, text: str, context: str) -> _Token:
        if self.peek.text != text or self.peek.kind not in ("op", "name"):
            self.fail(f"expected {text!r} {context}, found {_describe(self.peek)}")
        return self.advance()

    # -- grammar -------------------------------------------------------------------------------
    def parse(self) -> Formula:
        if self.peek.kind == "end":
            self.fail("the specification is empty")
        node = self.expression(0)
        if self.peek.kind != "end":
            self.fail(f"unexpected {_describe(self.peek)} after a complete formula")
        if not isinstance(node, Formula):
            self.fail(
                f"'{node}' is an arithmetic expression, not a formula: compare it, "
                f"e.g. '{node} > 0'",
                self.tokens[0],
            )
        return node

    def expression(self, min_bp: int) -> Node:
        left = self.prefix()
        while True:
            token = self.peek
            if token.text in ("!=", "!=="):
                self.fail("'not equal' comparisons are not supported; write not(a == b)")
            bp = _INFIX.get(token.text) if token.kind in ("op", "name") else None
            if bp is None or bp <= min_bp:
                return left
            self.advance()
            left = self.infix(left, token, bp)

    def prefix(self) -> Node:
        token = self.advance()
        if token.kind == "number":
            return Constant(token.value)
        if token.kind == "name":
            return self.prefix_name(token)
        if token.text == "(":
            inner = self.expression(0)
            if self.peek.text != ")":
                self.fail(
                    f"expected ')' to close the '(' at column {token.column}, "
                    f"found {_describe(self.peek)}"
                )
            self.advance()
            return inner
        if token.text == "-":
            operand = self.as_expr(self.expression(_UNARY_MINUS_BP), token, "'-'")
            return -operand  # Constant.__neg__ folds `-0.5` into one constant
        if token.text == "!":
            return Not(self.operand_formula(token))
        self.fail(
            "expected a formula or an expression (a number, a signal name, '(', 'not', "
            f"'always', 'eventually', ...), found {_describe(token)}",
            token,
        )

    def prefix_name(self, token: _Token) -> Node:
        name = token.text
        if name in _UNSUPPORTED:
            self.fail(_UNSUPPORTED[name], token)
        if name == "not":
            return Not(self.operand_formula(token))
        if name in ("true", "false"):
            return Truth(name == "true")
        if name in _PREFIX_TEMPORAL:
            interval = self.interval()
            return _PREFIX_TEMPORAL[name](self.operand_formula(token), interval)
        if name in _FUNCTIONS:
            self.expect("(", f"after {name!r}")
            arg = self.as_expr(self.expression(0), token, f"{name}()")
            self.expect(")", f"to close {name}(")
            return Function(name, arg)
        if name == "pow":
            self.expect("(", "after 'pow'")
            base = self.as_expr(self.expression(0), token, "pow()")
            self.expect(",", "between the two arguments of pow(")
            exponent = self.as_expr(self.expression(0), token, "pow()")
            self.expect(")", "to close pow(")
            return BinOp("pow", base, exponent)
        if name in _KEYWORDS:
            self.fail(f"{name!r} is an operator here, a formula or expression was expected", token)
        return Signal(name)

    def infix(self, left: Node, token: _Token, bp: int) -> Node:
        op = token.text
        if op == "[":
            return self.component(left, token)
        if op in ("until", "U"):
            interval = self.interval()
            right = self.expression(bp)
            return U(self.as_formula(left, token), self.as_formula(right, token), interval)
        right = self.expression(bp)
        if op in _CONNECTIVES:
            return _CONNECTIVES[op](self.as_formula(left, token), self.as_formula(right, token))
        lhs, rhs = self.as_expr(left, token, repr(op)), self.as_expr(right, token, repr(op))
        if bp == _INFIX["<"]:
            if self.peek.text in ("<", "<=", ">", ">=", "=="):
                self.fail("comparisons do not chain: write (a < b) and (b < c)")
            return Predicate(lhs, op, rhs)
        return BinOp(op, lhs, rhs)

    def component(self, vector: Node, token: _Token) -> Expr:
        index_token = self.advance()
        if index_token.kind != "number" or not index_token.text.isdigit():
            self.fail("expected a non-negative integer component index", index_token)
        self.expect("]", "to close the component index")
        return Component(self.as_expr(vector, token, "'[...]'"), int(index_token.text))

    def interval(self) -> Interval:
        if self.peek.text != "[":
            return Interval.UNBOUNDED
        start = self.advance()
        lo = self.bound(allow_inf=False)
        if self.peek.text not in (":", ","):
            self.fail(f"expected ':' or ',' between interval bounds, found {_describe(self.peek)}")
        self.advance()
        hi = self.bound(allow_inf=True)
        self.expect("]", "to close the interval")
        try:
            return Interval(lo, hi)
        except IntervalError as error:
            caret = " " * (start.column - 1) + "^"
            raise IntervalError(
                f"{error} (column {start.column})\n  {self.text}\n  {caret}"
            ) from None

    def bound(self, *, allow_inf: bool) -> float:
        sign = 1.0
        if self.peek.text == "-":
            self.advance()
            sign = -1.0
        token = self.advance()
        if token.kind == "name" and token.text == "inf" and allow_inf:
            return sign * math.inf
        if token.kind != "number":
            what = "a number or 'inf'" if allow_inf else "a number"
            self.fail(f"expected {what} as an interval bound, found {_describe(token)}", token)
        value = sign * token.value
        if self.peek.kind == "name" and self.peek.text in _TIME_UNITS:
            value /= _TIME_UNITS[self.advance().text]
        return value

    # -- type checks ---------------------------------------------------------------------------
    def operand_formula(self, token: _Token) -> Formula:
        return self.as_formula(self.expression(_PREFIX_OPERAND_BP), token)

    def as_formula(self, node: Node, token: _Token) -> Formula:
        if isinstance(node, Formula):
            return node
        self.fail(
            f"the operand of {token.text!r} must be a formula, but '{node}' is an arithmetic "
            f"expression; compare it, e.g. '{node} > 0'",
            token,
        )

    def as_expr(self, node: Node, token: _Token, where: str) -> Expr:
        if isinstance(node, Expr):
            return node
        self.fail(f"{where} takes arithmetic expressions, but '{node}' is a formula", token)


@lru_cache(maxsize=1024)
def parse(text: str) -> Formula:
    """Parse a specification into a :class:`~stlreward.logic.ast.Formula`.

    Args:
        text: the specification, e.g. ``"always((x < 0.5) and eventually[0:10](y > 0.1))"``.

    Returns:
        The formula; ``parse(str(phi)) == phi`` for every formula ``phi``.

    Raises:
        STLSyntaxError: the text does not parse; the message shows the column with a caret and
            says what was expected.
        IntervalError: an interval is negative or reversed.
        FormulaError: the text parses but is not a valid formula.
    """
    if not isinstance(text, str):
        raise FormulaError(f"a specification is a string, received {type(text).__name__}")
    return _Parser(text).parse()
