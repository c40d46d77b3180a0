"""The parser: syntax forms, precedence, round trips, and error messages with carets."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings

import stlreward as sr
from stlreward.errors import FormulaError, IntervalError, STLSyntaxError
from stlreward.logic import (
    KEYWORDS,
    Always,
    And,
    BinOp,
    Component,
    Constant,
    Eventually,
    Fall,
    Function,
    Historically,
    Iff,
    Implies,
    Interval,
    Next,
    Not,
    Once,
    Or,
    Predicate,
    Previous,
    Rise,
    Signal,
    Since,
    Until,
    Xor,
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
        # the rest of rtamt's discrete-time language
        ("historically[0:3] x > 0", Historically(px, Interval(0, 3))),
        ("H(x > 0)", Historically(px)),
        ("once[1,2](x > 0)", Once(px, Interval(1, 2))),
        ("O x > 0", Once(px)),
        ("x > 0 since[1:4] y > 0", Since(px, py, Interval(1, 4))),
        ("x > 0 S y > 0", Since(px, py)),
        ("prev x > 0", Previous(px)),
        ("Y x > 0", Previous(px)),
        ("s_prev(x > 0)", Previous(px, strong=True)),
        ("sY x > 0", Previous(px, strong=True)),
        ("next x > 0", Next(px)),
        ("X x > 0", Next(px)),
        ("s_next x > 0", Next(px, strong=True)),
        ("sX x > 0", Next(px, strong=True)),
        ("rise(x > 0)", Rise(px)),
        ("fall(x > 0)", Fall(px)),
        ("x > 0 iff y > 0", Iff(px, py)),
        ("x > 0 <-> y > 0", Iff(px, py)),
        ("x > 0 xor y > 0", Xor(px, py)),
        ("x !== 1", Predicate(x, "!==", Constant(1.0))),
        ("x != 1", Predicate(x, "!==", Constant(1.0))),
        # bare expressions and numbers are formulas: e means e > 0 (robustness e)
        ("always(x)", Always(px)),
        ("x", px),
        ("x + 1", Predicate(BinOp("+", x, Constant(1.0)), ">", Constant(0.0))),
        ("not x", Not(px)),
        ("rise(x)", Rise(px)),
        ("0.5", Predicate(Constant(0.5), ">", Constant(0.0))),
        # rtamt 0.4.10's precedence: xor < iff < implies < or < and < since < until < prefix
        ("x xor y iff z", Xor(px, Iff(py, pz))),
        ("x iff y -> z", Iff(px, Implies(py, pz))),
        ("x since y until z", Since(px, Until(py, pz))),
        ("x until y since z", Since(Until(px, py), pz)),
        ("x and y since z", And(px, Since(py, pz))),
        ("x since y since z", Since(Since(px, py), pz)),
        ("prev x until y", Until(Previous(px), py)),
        ("historically x and y", And(Historically(px), py)),
        ("x + y - z > 0", Predicate(BinOp("-", BinOp("+", x, y), z), ">", Constant(0.0))),
        ("x * y / z > 0", Predicate(BinOp("/", BinOp("*", x, y), z), ">", Constant(0.0))),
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
        ("(x > 0) + 1 > 2", 9, "'\\+' takes arithmetic expressions, but 'x > 0' is a formula"),
        ("x < y < z", 7, "comparisons do not chain"),
        ("F[0:](x > 0)", 5, "expected a number or 'inf' as an interval bound"),
        ("F[0 5](x > 0)", 5, "expected ':' or ','"),
        ("x > 0)", 6, "unexpected '\\)' after a complete formula"),
        ("", 1, "empty"),
        ("x unless y", 3, "'unless' is not supported"),
        ("x - y + z > 0", 7, "rtamt 0.4.10 reads 'a - b \\+ c' as 'a - \\(b \\+ c\\)'"),
        ("x / y * z > 0", 7, "parenthesise"),
        ("rise x", 6, "expected '\\(' after 'rise'"),
        ("pow(x) > 1", 6, "expected ','"),
        ("prev", 5, "expected a formula or an expression"),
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
    with pytest.raises(FormulaError, match="must be a formula or an expression"):
        (a > 0) & "x"  # type: ignore[operator]
    with pytest.raises(FormulaError, match="finite"):
        a > math.inf  # noqa: B015
    with pytest.raises(FormulaError, match="identifier"):
        sr.signal("x y")


def test_the_dsl_builds_the_past_operators() -> None:
    a, b = sr.signals("x y")
    assert (
        sr.logic.H(a > 0, (0, 3))
        == sr.logic.historically(a > 0, (0, 3))
        == parse("historically[0:3](x > 0)")
    )
    assert sr.logic.O(a) == (a > 0).once() == parse("once x")
    assert (
        sr.logic.S(a > 0, b > 0, (1, 2))
        == (a > 0).since(b > 0, (1, 2))
        == parse("x > 0 since[1:2] y > 0")
    )
    assert sr.logic.previous(a, strong=True) == parse("s_prev x")
    assert sr.logic.next_step(a) == parse("next x")
    assert sr.logic.rise(a) == parse("rise(x)")
    assert sr.logic.fall(a) == parse("fall(x)")
    assert (a > 0).iff(b > 0) == parse("x > 0 iff y > 0")
    assert (a > 0) ^ (b > 0) == (a > 0).xor(b > 0) == parse("x > 0 xor y > 0")
    assert a.ne(1) == parse("x !== 1")
    assert sr.G(a) == parse("always(x)")


def test_deep_nesting_parses_prints_and_hashes() -> None:
    """No RecursionError at any depth (parser, str, repr, hash, ==)."""
    deep = parse("G(" * 5000 + "x<1" + ")" * 5000)
    node = deep
    for _ in range(5000):
        assert isinstance(node, Always)
        node = node.arg
    assert node == Predicate(x, "<", Constant(1.0))
    assert parse(str(deep)) == deep
    assert repr(deep) == str(deep)
    assert hash(parse(str(deep))) == hash(deep)
    assert deep != parse("G(" * 4999 + "x<1" + ")" * 4999)


def test_long_chains_parse_print_and_hash() -> None:
    text = " and ".join(f"x > {i}" for i in range(3000))
    chain = parse(text)
    assert str(chain) == " and ".join(f"(x > {i})" for i in range(3000))
    assert parse(str(chain)) == chain
    assert hash(parse(repr(chain))) == hash(chain)
    # built in Python, nested to the right: prints with 3000 levels of parentheses
    right = Predicate(x, ">", Constant(0.0))
    for i in range(1, 3000):
        right = Or(Predicate(x, ">", Constant(float(i))), right)
    assert parse(str(right)) == right


@pytest.mark.parametrize("name", sorted(KEYWORDS))
def test_keywords_cannot_name_signals(name: str) -> None:
    """`F` (force), `U` (input), `true`, `abs`, ... would not parse back."""
    with pytest.raises(FormulaError, match=f"{name!r} is a keyword"):
        sr.signal(name)
    with pytest.raises(FormulaError, match="is a keyword"):
        sr.signals(f"x {name}")


@pytest.mark.parametrize("name", ["f", "u", "F_", "Force", "U1", "G_x", "true_", "abs_x", "inf"])
def test_names_near_keywords_round_trip(name: str) -> None:
    phi = sr.G(sr.signal(name) > 0) & sr.signal(name).ne(1)
    assert parse(str(phi)) == phi


def test_the_parser_never_evaluates_python() -> None:
    with pytest.raises(STLSyntaxError):
        parse("__import__('os').system('true') > 0")
