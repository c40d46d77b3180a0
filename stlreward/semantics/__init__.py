"""The semantics: algebras and the evaluation engine. Depends on :mod:`stlreward.logic` only."""

from stlreward.semantics.algebra import CLASSICAL, FILTERING, Algebra, Filtering, Smooth
from stlreward.semantics.evaluate import Plan, compile_formula, robustness

__all__ = [
    "CLASSICAL",
    "FILTERING",
    "Algebra",
    "Filtering",
    "Plan",
    "Smooth",
    "compile_formula",
    "robustness",
]
