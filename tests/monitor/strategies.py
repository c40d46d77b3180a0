"""Formulas the monitor accepts: the package's random formulas with every future bound closed."""

from __future__ import annotations

import dataclasses

from hypothesis import strategies as st

from stlreward.logic import Always, Eventually, Formula, Interval, Until
from tests.strategies import classic_formulas, formulas, future_formulas


def bounded(formula: Formula) -> Formula:
    """``formula`` with each unbounded always/eventually/until given the window [lo, lo + 3]."""
    changes = {
        field.name: bounded(value)
        for field in dataclasses.fields(formula)  # type: ignore[arg-type]
        if isinstance(value := getattr(formula, field.name), Formula)
    }
    if isinstance(formula, Always | Eventually | Until) and formula.interval.hi == float("inf"):
        changes["interval"] = Interval(formula.interval.lo, formula.interval.lo + 3)
    return dataclasses.replace(formula, **changes) if changes else formula  # type: ignore[type-var]


def monitored_formulas(semantics: str = "classical") -> st.SearchStrategy[Formula]:
    """Bounded-future formulas of every operator ``semantics`` defines."""
    if semantics in ("agm", "cumulative"):
        return classic_formulas().map(bounded)
    if semantics == "smooth":
        return formulas().map(bounded).map(without_since)
    return formulas().map(bounded)


def monitored_future_formulas() -> st.SearchStrategy[Formula]:
    """Bounded formulas of the future fragment."""
    return future_formulas().map(bounded)


def without_since(formula: Formula) -> Formula:
    """``formula`` with each ``φ since_I ψ`` replaced by ``once_I ψ`` (for semantics without a
    streaming since)."""
    from stlreward.logic import Once, Since

    changes = {
        field.name: without_since(value)
        for field in dataclasses.fields(formula)  # type: ignore[arg-type]
        if isinstance(value := getattr(formula, field.name), Formula)
    }
    rebuilt = dataclasses.replace(formula, **changes) if changes else formula  # type: ignore[type-var]
    if isinstance(rebuilt, Since):
        return Once(rebuilt.right, rebuilt.interval)
    return rebuilt
