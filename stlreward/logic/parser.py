"""Parse STL specifications written as text.

Accepts rtamt 0.4.10's discrete-time syntax (``StlDiscreteTimeSpecification``): ``always``,
``eventually``, ``until``, ``historically``, ``once``, ``since`` (intervals ``[a:b]`` or
``[a,b]``), ``next``/``s_next``, ``prev``/``s_prev``, ``rise(φ)``/``fall(φ)``, ``not``, ``and``,
``or``, ``implies``, ``iff``, ``xor``, their short forms (``G F U H O S X Y sX sY ! & | -> <->``),
arithmetic, ``abs``/``sqrt``/``exp``/``pow``, comparisons (``== !==`` and the orders), bare
signals, expressions and numbers as formulas (``always(req)``: an expression ``e`` used as a
formula is ``e > 0``, whose classical robustness is ``e``), plus ``true``/``false``, ``inf`` as
an interval end, ``norm(v)``, components ``v[i]`` and the unit suffixes ``deg`` and ``deg/s``
(converted to radians).

Precedence, loosest first, as in rtamt 0.4.10 so that pasted specs keep their meaning (every
binary operator is left-associative): ``xor``, ``iff``, ``implies``, ``or``, ``and``,
``since``, ``until``, the prefix operators (``not``, ``always``, ``eventually``,
``historically``, ``once``, ``next``, ``prev``, …), comparisons, ``+ -``, ``* /``, unary minus.
rtamt 0.4.10 gives ``+`` its own level above ``-`` (and ``*`` above ``/``), so it reads
``a - b + c`` as ``a - (b + c)``; rather than silently disagree with it or with arithmetic, the
parser refuses ``a - b + c`` and ``a / b * c`` unparenthesised.

The parser is hand-written (a Pratt parser whose pending operators sit on an explicit stack)
rather than generated: it lets every error name the column, what was expected and what was
found, it needs no dependency, it reads formulas nested to any depth without recursion, and
the whole grammar stays readable in one place. It never evaluates the text: a spec is data.

Example:
    >>> from stlreward.logic import parse
    >>> print(parse("G(F(abs(x_dot) < 0.01) & abs(x) < 0.5)"))
    always(eventually(abs(x_dot) < 0.01) and (abs(x) < 0.5))
    >>> print(parse("historically[0:3] req -> once gnt"))
    historically[0:3](req > 0) implies once(gnt > 0)
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import NoReturn

from stlreward.errors import FormulaError, IntervalError, STLSyntaxError
from stlreward.logic.ast import (
    KEYWORDS,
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
    Next,
    Node,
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
    _as_formula,
)

__all__ = ["parse"]

_TOKEN = re.compile(
    r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z_0-9]*)
  | (?P<op><->|<=|>=|==|->|!==|!=|[-+*/()\[\],:<>!&|])
    """,
    re.VERBOSE,
)
# A unit suffix right after a number: `2 deg`, `5deg/s` (degrees and degrees per second).
_ANGLE_UNIT = re.compile(r"\s*deg(/s)?(?![A-Za-z_0-9])")
_TIME_UNITS = {"s": 1.0, "ms": 1e3, "us": 1e6, "ns": 1e9}

_Build = Callable[[Formula, Interval], Formula]
# Prefix temporal operators that take an interval.
_PREFIX_TEMPORAL: dict[str, _Build] = {
    "always": Always,
    "G": Always,
    "eventually": Eventually,
    "F": Eventually,
    "historically": Historically,
    "H": Historically,
    "once": Once,
    "O": Once,
}
# Prefix operators of one step: (node type, strong).
_PREFIX_STEP: dict[str, tuple[type[Next] | type[Previous], bool]] = {
    "next": (Next, False),
    "X": (Next, False),
    "s_next": (Next, True),
    "sX": (Next, True),
    "prev": (Previous, False),
    "Y": (Previous, False),
    "s_prev": (Previous, True),
    "sY": (Previous, True),
}
_EXPR_FUNCTIONS = {"abs", "sqrt", "exp", "norm"}
_FORMULA_FUNCTIONS: dict[str, type[Rise] | type[Fall]] = {"rise": Rise, "fall": Fall}
_UNSUPPORTED = {
    "unless": "'unless' is not supported (rtamt 0.4.10 cannot evaluate it either); write "
    "(a until b) or always(a)",
}
_UNSUPPORTED["W"] = _UNSUPPORTED["unless"]

# Binding powers: a larger number binds tighter.
_INFIX = {
    "xor": 1,
    "iff": 2,
    "<->": 2,
    "implies": 3,
    "->": 3,
    "or": 4,
    "|": 4,
    "and": 5,
    "&": 5,
    "since": 6,
    "S": 6,
    "until": 7,
    "U": 7,
    "<": 9,
    "<=": 9,
    ">": 9,
    ">=": 9,
    "==": 9,
    "!==": 9,
    "!=": 9,
    "+": 10,
    "-": 10,
    "*": 11,
    "/": 11,
    "[": 13,
}
_PREFIX_OPERAND_BP = 8  # the operand of not/always/prev/...: tighter than until
_COMPARISON_BP = 9
_UNARY_MINUS_BP = 12
_CONNECTIVES: dict[str, type[And] | type[Or] | type[Implies] | type[Iff] | type[Xor]] = {
    "xor": Xor,
    "iff": Iff,
    "<->": Iff,
    "implies": Implies,
    "->": Implies,
    "or": Or,
    "|": Or,
    "and": And,
    "&": And,
}
_BINARY_TEMPORAL = {"until": Until, "U": Until, "since": Since, "S": Since}
# rtamt 0.4.10 binds the second operator tighter than the first: `a - b + c` is `a - (b + c)`.
_RTAMT_REGROUPS = {("-", "+"), ("/", "*")}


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


@dataclass
class _Frame:
    """An operator waiting for its operand (or, for a call, its next argument)."""

    kind: str  # "prefix", "infix", "paren" or "call"
    token: _Token
    bp: int  # operators binding tighter than this continue the operand
    left: Node | None = None  # infix: the left operand
    interval: Interval = Interval.UNBOUNDED
    args: list[Expr] = field(default_factory=list)  # call: the arguments read so far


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
        stack: list[_Frame] = []
        node: Node | None = None
        while True:
            if node is None:  # an operand is due: an atom, or a prefix operator for it
                node = self.prefix(stack)
                continue
            token = self.peek
            if token.text in _UNSUPPORTED and token.kind == "name":
                self.fail(_UNSUPPORTED[token.text])
            bp = _INFIX.get(token.text) if token.kind in ("op", "name") else None
            if bp is not None and bp > (stack[-1].bp if stack else 0):
                self.advance()
                if token.text == "[":
                    node = self.component(node, token)
                    continue
                interval = self.interval() if token.text in _BINARY_TEMPORAL else Interval.UNBOUNDED
                stack.append(_Frame("infix", token, bp, node, interval))
                node = None
                continue
            if not stack:
                if token.kind != "end":
                    self.fail(f"unexpected {_describe(token)} after a complete formula")
                return self.as_formula(node, self.tokens[0])
            node = self.reduce(stack, node)

    def prefix(self, stack: list[_Frame]) -> Node | None:
        """Read an atom and return it, or push the prefix operator that starts here."""
        token = self.advance()
        if token.kind == "number":
            return Constant(token.value)
        if token.kind == "name":
            return self.prefix_name(token, stack)
        if token.text == "(":
            stack.append(_Frame("paren", token, 0))
            return None
        if token.text == "-":
            stack.append(_Frame("prefix", token, _UNARY_MINUS_BP))
            return None
        if token.text == "!":
            stack.append(_Frame("prefix", token, _PREFIX_OPERAND_BP))
            return None
        self.fail(
            "expected a formula or an expression (a number, a signal name, '(', 'not', "
            f"'always', 'eventually', ...), found {_describe(token)}",
            token,
        )

    def prefix_name(self, token: _Token, stack: list[_Frame]) -> Node | None:
        name = token.text
        if name in _UNSUPPORTED:
            self.fail(_UNSUPPORTED[name], token)
        if name in ("true", "false"):
            return Truth(name == "true")
        if name == "not" or name in _PREFIX_STEP:
            stack.append(_Frame("prefix", token, _PREFIX_OPERAND_BP))
            return None
        if name in _PREFIX_TEMPORAL:
            stack.append(_Frame("prefix", token, _PREFIX_OPERAND_BP, interval=self.interval()))
            return None
        if name in _EXPR_FUNCTIONS or name in _FORMULA_FUNCTIONS or name == "pow":
            self.expect("(", f"after {name!r}")
            stack.append(_Frame("call", token, 0))
            return None
        if name in KEYWORDS:
            self.fail(f"{name!r} is an operator here, a formula or expression was expected", token)
        return Signal(name)

    def reduce(self, stack: list[_Frame], node: Node) -> Node | None:
        """Give ``node`` to the operator on top of the stack; None while a call reads on."""
        frame = stack.pop()
        token = frame.token
        if frame.kind == "paren":
            if self.peek.text != ")":
                self.fail(
                    f"expected ')' to close the '(' at column {token.column}, "
                    f"found {_describe(self.peek)}"
                )
            self.advance()
            return node
        if frame.kind == "call":
            return self.call(stack, frame, node)
        if frame.kind == "prefix":
            if token.text == "-":
                return -self.as_expr(node, token, "'-'")  # Constant.__neg__ folds `-0.5`
            operand = self.as_formula(node, token)
            if token.text in ("not", "!"):
                return Not(operand)
            if token.text in _PREFIX_TEMPORAL:
                return _PREFIX_TEMPORAL[token.text](operand, frame.interval)
            step, strong = _PREFIX_STEP[token.text]
            return step(operand, strong)
        return self.infix(frame, node)

    def call(self, stack: list[_Frame], frame: _Frame, node: Node) -> Node | None:
        name = frame.token.text
        if name in _FORMULA_FUNCTIONS:
            self.expect(")", f"to close {name}(")
            return _FORMULA_FUNCTIONS[name](self.as_formula(node, frame.token))
        frame.args.append(self.as_expr(node, frame.token, f"{name}()"))
        if name == "pow" and len(frame.args) == 1:
            self.expect(",", "between the two arguments of pow(")
            stack.append(frame)
            return None
        self.expect(")", f"to close {name}(")
        if name == "pow":
            return BinOp("pow", *frame.args)
        return Function(name, frame.args[0])

    def infix(self, frame: _Frame, right: Node) -> Node:
        op, token, left = frame.token.text, frame.token, frame.left
        assert left is not None  # an infix frame holds its left operand
        if op in _CONNECTIVES:
            return _CONNECTIVES[op](self.as_formula(left, token), self.as_formula(right, token))
        if op in _BINARY_TEMPORAL:
            return _BINARY_TEMPORAL[op](
                self.as_formula(left, token), self.as_formula(right, token), frame.interval
            )
        lhs, rhs = self.as_expr(left, token, repr(op)), self.as_expr(right, token, repr(op))
        if frame.bp == _COMPARISON_BP:
            if _INFIX.get(self.peek.text) == _COMPARISON_BP:
                self.fail("comparisons do not chain: write (a < b) and (b < c)")
            return Predicate(lhs, "!==" if op == "!=" else op, rhs)
        if (op, self.peek.text) in _RTAMT_REGROUPS:
            self.fail(
                f"rtamt 0.4.10 reads 'a {op} b {self.peek.text} c' as "
                f"'a {op} (b {self.peek.text} c)', arithmetic as '(a {op} b) {self.peek.text} c': "
                "parenthesise to say which"
            )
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
        lo, lo_unit = self.bound(allow_inf=False)
        if self.peek.text not in (":", ","):
            self.fail(f"expected ':' or ',' between interval bounds, found {_describe(self.peek)}")
        self.advance()
        hi, hi_unit = self.bound(allow_inf=True)
        self.expect("]", "to close the interval")
        # rtamt's rule: a bound without a unit takes the other bound's (`[1:2000ms]` is 1 ms to
        # 2000 ms); with none, bounds are in the spec's time unit (dt's).
        lo /= _TIME_UNITS[lo_unit or hi_unit or "s"]
        hi /= _TIME_UNITS[hi_unit or lo_unit or "s"]
        try:
            return Interval(lo, hi)
        except IntervalError as error:
            caret = " " * (start.column - 1) + "^"
            raise IntervalError(
                f"{error} (column {start.column})\n  {self.text}\n  {caret}"
            ) from None

    def bound(self, *, allow_inf: bool) -> tuple[float, str | None]:
        """A bound's number and its time unit (None where it has none)."""
        sign = 1.0
        if self.peek.text == "-":
            self.advance()
            sign = -1.0
        token = self.advance()
        if token.kind == "name" and token.text == "inf" and allow_inf:
            return sign * math.inf, None
        if token.kind != "number":
            what = "a number or 'inf'" if allow_inf else "a number"
            self.fail(f"expected {what} as an interval bound, found {_describe(token)}", token)
        value = sign * token.value
        if self.peek.kind == "name" and self.peek.text in _TIME_UNITS:
            return value, self.advance().text
        return value, None

    # -- type checks ---------------------------------------------------------------------------
    def as_formula(self, node: Node, token: _Token) -> Formula:
        # An expression where a formula is due means `e > 0` (rtamt: robustness = e).
        return _as_formula(node, token.text)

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
        FormulaError: the text parses but is not a valid formula (e.g. a keyword as a name).
    """
    if not isinstance(text, str):
        raise FormulaError(f"a specification is a string, received {type(text).__name__}")
    return _Parser(text).parse()
