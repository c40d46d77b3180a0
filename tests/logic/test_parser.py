"""The parser: syntax forms, precedence, round trips, and error messages with carets."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings

import stlreward as sr
from stlreward.errors import FormulaError, IntervalError, STLSyntaxError
from stlreward.logic import (
    Always,
    And,
    BinOp,
    Component,
    Constant,
    Eventually,
    Function,
    Implies,
    Interval,
    Not,
    Or,
    Predicate,
    Signal,
    Until,
    parse,
)
from tests.strategies import formulas

x, y, z = Signal("x"), Signal("y"), Signal("z")
px, py, pz = (Predicate(s, ">", Constant(0.0)) for s in (x, y, z))


@settings(max_examples=300, deadline=None)
@given(formulas(max_leaves=8))
def test_printing_parses_back_to_the_same_formula(phi: sr.Formula) -> None:
    assert parse(str(phi)) == phi
    assert hash(parse(str(phi))) == hash(phi)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("always x > 0", Always(px)),
        ("G(x > 0)", Always(px)),
        ("eventually[0:10](x > 0)", Eventually(px, Interval(0, 10))),
        ("F[0,10](x > 0)", Eventually(px, Interval(0, 10))),
        ("F[2,inf](x > 0)", Eventually(px, Interval(2, math.inf))),
        ("F[0:inf](x > 0)", Eventually(px)),
        ("x > 0 until y > 0", Until(px, py)),
        ("(x > 0) U[1,2] (y > 0)", Until(px, py, Interval(1, 2))),
        ("x>0 and y>0", And(px, py)),
        ("x>0 & y>0", And(px, py)),
        ("x>0 or y>0", Or(px, py)),
        ("x>0 | y>0", Or(px, py)),
        ("not x>0", Not(px)),
        ("!(x>0)", Not(px)),
        ("x>0 implies y>0", Implies(px, py)),
        ("x>0 -> y>0", Implies(px, py)),
        # precedence and associativity follow rtamt 0.4.10
        ("x>0 and y>0 or z>0", Or(And(px, py), pz)),
        ("x>0 or y>0 and z>0", Or(px, And(py, pz))),
        ("x>0 implies y>0 implies z>0", Implies(Implies(px, py), pz)),
        ("x>0 or y>0 implies z>0", Implies(Or(px, py), pz)),
        ("always x>0 and y>0", And(Always(px), py)),
        ("not x>0 until y>0", Until(Not(px), py)),
        ("x>0 and y>0 until z>0", And(px, Until(py, pz))),
        ("x>0 until y>0 until z>0", Until(Until(px, py), pz)),
        ("x - y - z > 0", Predicate(BinOp("-", BinOp("-", x, y), z), ">", Constant(0.0))),
        ("x - y * z > 0", Predicate(BinOp("-", x, BinOp("*", y, z)), ">", Constant(0.0))),
        ("x > -0.5", Predicate(x, ">", Constant(-0.5))),
        ("abs(x) < 1e-3", Predicate(Function("abs", x), "<", Constant(1e-3))),
        (
            "norm(x - y) <= 0.05",
            Predicate(Function("norm", BinOp("-", x, y)), "<=", Constant(0.05)),
        ),
        ("x[2] == 1", Predicate(Component(x, 2), "==", Constant(1.0))),
        ("x < 2 deg", Predicate(x, "<", Constant(math.radians(2)))),
        ("x < 2deg", Predicate(x, "<", Constant(math.radians(2)))),
        ("x <= 5 deg/s", Predicate(x, "<=", Constant(math.radians(5)))),
        ("G[0:20ms](x > 0)", Always(px, Interval(0, 0.02))),
        ("pow(x, 2) > 1", Predicate(BinOp("pow", x, Constant(2.0)), ">", Constant(1.0))),
    ],
)
def test_syntax(text: str, expected: sr.Formula) -> None:
    assert parse(text) == expected


def test_the_dsl_builds_the_same_ast() -> None:
    a, b = sr.signals("x y")
    assert sr.G((a < 0.5) & sr.F(b > 0.1, interval=(0, 10))) == parse(
        "always((x<0.5) and eventually[0:10](y>0.1))"
    )
    x_dot, theta, pos = sr.signals("x_dot theta pos")
    cartpole = sr.G(sr.F(abs(x_dot) < 0.01) & (abs(theta) < math.radians(2)) & (abs(a) < 0.5))
    assert cartpole == parse("G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)")
    assert sr.U(a > 0, b > 0, (1, 2)) == parse("x > 0 until[1:2] y > 0")
    assert (a > 0).implies(b > 0) == ((a > 0) >> (b > 0)) == parse("x > 0 -> y > 0")
    assert ~(a > 0) | (b > 0) == parse("!(x > 0) | y > 0")
    assert (sr.norm(pos - 1) < 2 * a) == parse("norm(pos - 1) < 2 * x")
    assert pos[0].eq(-a) == parse("pos[0] == -x")
    assert ((1 - a) / 2 >= b**2) == parse("(1 - x) / 2 >= pow(y, 2)")


def test_formulas_are_hashable_values() -> None:
    assert len({parse("G(x > 0)"), sr.G(sr.signal("x") > 0), parse("always(x>0)")}) == 1
    with pytest.raises(AttributeError):
        parse("G(x > 0)").arg = None  # type: ignore[misc]


def test_chained_comparison_in_python_is_an_error() -> None:
    a = sr.signal("x")
    with pytest.raises(TypeError, match="has no truth value"):
        0 < a < 1  # noqa: B015


@pytest.mark.parametrize(
    ("text", "column", "message"),
    [
        (
            "always((x<0.5) and eventually[0:10](y>0.1)",
            43,
            r"expected '\)' to close the '\(' at column 7",
        ),
        ("x > 0 and", 10, "expected a formula or an expression"),
        ("x > 0 $ y", 7, "unexpected character '\\$'"),
        ("x + 1", 1, "arithmetic expression, not a formula"),
        ("G(x)", 1, "must be a formula, but 'x' is an arithmetic expression"),
        ("(x > 0) + 1 > 2", 9, "'\\+' takes arithmetic expressions, but 'x > 0' is a formula"),
        ("x < y < z", 7, "comparisons do not chain"),
        ("F[0:](x > 0)", 5, "expected a number or 'inf' as an interval bound"),
        ("F[0 5](x > 0)", 5, "expected ':' or ','"),
        ("x > 0)", 6, "unexpected '\\)' after a complete formula"),
        ("", 1, "empty"),
        ("once(x > 0)", 1, "past-time operators"),
        ("x != 1", 3, "not equal"),
        ("v[1.5] > 0", 3, "non-negative integer component index"),
        ("abs(x > 0) > 1", 1, "abs\\(\\) takes arithmetic expressions"),
        ("x > 0 and and y > 0", 11, "'and' is an operator here"),
    ],
)
def test_syntax_errors_show_the_column(text: str, column: int, message: str) -> None:
    with pytest.raises(STLSyntaxError, match=message) as info:
        parse(text)
    assert info.value.column == column
    lines = str(info.value).splitlines()
    assert lines[1] == "  " + text
    assert lines[2] == "  " + " " * (column - 1) + "^"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("G[5:2](x > 0)", "reversed"),
        ("G[-1:2](x > 0)", "starts before 0"),
        ("F[inf:inf](x>0)", "expected a number"),
    ],
)
def test_bad_intervals(text: str, message: str) -> None:
    with pytest.raises((IntervalError, STLSyntaxError), match=message) as info:
        parse(text)
    assert "^" in str(info.value)


def test_bad_intervals_in_python() -> None:
    a = sr.signal("x")
    with pytest.raises(IntervalError, match="reversed"):
        sr.G(a > 0, (3, 1))
    with pytest.raises(IntervalError, match="starts before 0"):
        sr.F(a > 0, (-1, 1))
    with pytest.raises(IntervalError, match="NaN"):
        sr.F(a > 0, (0, math.nan))
    with pytest.raises(IntervalError, match="pair"):
        sr.F(a > 0, 5)  # type: ignore[arg-type]


def test_bad_python_operands() -> None:
    a = sr.signal("x")
    with pytest.raises(FormulaError, match="received 'one'"):
        a > "one"  # noqa: B015
    with pytest.raises(FormulaError, match="must be a formula"):
        (a > 0) & a  # type: ignore[operator]
    with pytest.raises(FormulaError, match="finite"):
        a > math.inf  # noqa: B015
    with pytest.raises(FormulaError, match="identifier"):
        sr.signal("x y")


def test_the_parser_never_evaluates_python() -> None:
    with pytest.raises(STLSyntaxError):
        parse("__import__('os').system('true') > 0")
