"""The semantics: algebras and the evaluation engine. Depends on :mod:`stlreward.logic` only."""

from stlreward.semantics.agm import AGM
from stlreward.semantics.algebra import CLASSICAL, FILTERING, Algebra, Filtering, Smooth
from stlreward.semantics.cumulative import Cumulative
from stlreward.semantics.evaluate import Plan, compile_formula, robustness
from stlreward.semantics.explain import Explanation, explain
from stlreward.semantics.named import SEMANTICS

__all__ = [
    "AGM",
    "CLASSICAL",
    "FILTERING",
    "SEMANTICS",
    "Algebra",
    "Cumulative",
    "Explanation",
    "Filtering",
    "Plan",
    "Smooth",
    "compile_formula",
    "explain",
    "robustness",
]
