"""Walks and dispatch: every node class has one visitor method, dispatch finds it, and the
children-first walk gives each node once, after its children, at any depth."""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import pytest

from stlreward.errors import FormulaError
from stlreward.logic import Always, And, Formula, Signal, ast, parse
from stlreward.logic.traversal import (
    EXPRESSIONS,
    FORMULAS,
    ExprVisitor,
    FormulaVisitor,
    children,
    children_first,
    dispatch,
    is_vector,
)


def concrete_node_classes() -> set[type]:
    """The public node classes of the AST module (the bases Expr and Formula apart)."""
    return {
        value
        for name, value in vars(ast).items()
        if inspect.isclass(value)
        and issubclass(value, ast.Node)
        and not name.startswith("_")
        and value not in (ast.Node, ast.Expr, ast.Formula)
    }


def visitor_methods(protocol: type) -> set[str]:
    return {name for name in vars(protocol) if name.startswith("visit_")}


def test_every_node_class_is_a_kind_dispatch_knows() -> None:
    assert set(EXPRESSIONS) | set(FORMULAS) == concrete_node_classes()


def test_the_visitors_have_one_method_per_kind() -> None:
    assert visitor_methods(ExprVisitor) == {f"visit_{k.__name__.lower()}" for k in EXPRESSIONS}
    assert visitor_methods(FormulaVisitor) == {f"visit_{k.__name__.lower()}" for k in FORMULAS}


class Names:
    def visit_always(self, node: Always) -> str:
        return "always"

    def visit_and(self, node: And) -> str:
        return "and"

    def visit_signal(self, node: Signal) -> str:
        return "signal"


def test_dispatch_calls_the_method_of_the_node_kind() -> None:
    visitor = Names()
    assert dispatch(parse("G(x > 0)"), visitor) == "always"
    assert dispatch(parse("(x > 0) and (y > 0)"), visitor) == "and"
    assert dispatch(Signal("x"), visitor) == "signal"


@dataclass(frozen=True, slots=True, repr=False, eq=False)
class Conjunction(And):
    """A user's subclass of a node class."""


def test_a_subclass_is_visited_as_its_node_class() -> None:
    x = Signal("x")
    assert dispatch(Conjunction(x > 0, x < 1), Names()) == "and"


class Unknown(Formula):
    __slots__ = ()

    def _pieces(self) -> tuple[str, ...]:
        return ("unknown",)

    def _fields(self) -> tuple[object, ...]:
        return ()


def test_a_node_of_no_known_kind_is_refused() -> None:
    with pytest.raises(FormulaError, match="Unknown is not a kind of node"):
        dispatch(Unknown(), Names())


def test_children_first_gives_each_node_once_after_its_children() -> None:
    shared = parse("x > 0")
    formula = And(Always(shared), shared)
    order: list[Formula] = []
    for node in children_first(formula, Formula.children, lambda f: f in order):
        order.append(node)
    assert order == [shared, Always(shared), formula]


def test_children_first_walks_a_deep_formula_without_recursion() -> None:
    deep = parse(" and ".join(f"(x > {i})" for i in range(5000)))
    done: set[int] = set()
    for node in children_first(deep, children, lambda n: id(n) in done):
        assert all(id(child) in done for child in children(node))
        done.add(id(node))
    assert id(deep) in done


def test_is_vector_follows_norm_and_components() -> None:
    vectors = {"v"}
    assert is_vector(parse("norm(v - w) > 0").left.arg, vectors)
    assert not is_vector(parse("norm(v) > 0").left, vectors)
    assert not is_vector(parse("v[0] + 1 > 0").left, vectors)
