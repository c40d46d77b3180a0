"""Random and mutated spec strings: a formula whose robustness is computable, or an STLError."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import stlreward as sr
from stlreward.logic import Formula
from tests.fuzz.utils import FUZZ, outcome, refused

# Every token of the grammar (docs/syntax.md), numbers that overflow or are not numbers, and
# characters outside ASCII.
TOKENS = [
    "always",
    "eventually",
    "until",
    "G",
    "F",
    "U",
    "and",
    "or",
    "not",
    "implies",
    "&",
    "|",
    "!",
    "->",
    "true",
    "false",
    "<",
    "<=",
    ">",
    ">=",
    "==",
    "!=",
    "+",
    "-",
    "*",
    "/",
    "abs",
    "sqrt",
    "exp",
    "pow",
    "norm",
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    "inf",
    "nan",
    "1e400",
    "-1e400",
    "0",
    "1",
    "2.5",
    "1e-3",
    "deg",
    "deg/s",
    "s",
    "ms",
    "x",
    "y",
    "v",
    "v[0]",
    "v[1]",
    "once",
    "next",
    "é",
    "∧",
    "ℝ",
    "\u00a0",
    "\t",
    " ",
    "0x10",
    "1_000",
    "--",
    "'",
    '"',
    "\\",
]
VALID = [
    "G(F(abs(x) < 0.01) & abs(y) < 2 deg & x < 0.5)",
    "always((x < 0.5) and eventually[0:2](y > 0.1))",
    "G[0,3](x > 0 -> F[1,2](y > 0.1)) | (x < 0.5 U[0,2] y > 0)",
    "F[0,2](norm(v) <= 1) & G(v[0] - x >= -2)",
    "!(x == 1) & G(pow(x, 2) + sqrt(abs(y)) / 2 <= exp(1))",
]

token_soup = st.lists(st.sampled_from(TOKENS), max_size=14).map(" ".join)


@st.composite
def mutated(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(VALID))
    for _ in range(draw(st.integers(1, 3))):
        at = draw(st.integers(0, len(text)))
        kind = draw(st.sampled_from(["insert", "delete", "replace"]))
        piece = draw(st.one_of(st.sampled_from(TOKENS), st.characters(codec="utf-8")))
        if kind == "insert":
            text = text[:at] + piece + text[at:]
        elif kind == "delete":
            text = text[:at] + text[at + 1 :]
        else:
            text = text[:at] + piece + text[at + len(piece) :]
    return text


SIGNALS = {
    "x": np.sin(np.arange(8.0)),
    "y": np.cos(np.arange(8.0)),
    "v": np.stack([np.arange(8.0), -np.arange(8.0)], axis=-1),
}


def _check(text: str) -> None:
    formula = outcome(lambda: sr.parse(text))
    if refused(formula):
        return
    assert isinstance(formula, Formula)
    for semantics in ("classical", "filtering"):
        rho = outcome(lambda: sr.robustness(formula, SIGNALS, semantics, dt=1.0))  # noqa: B023
        if not refused(rho):
            assert rho.shape == (8,)
            assert rho.dtype == np.float64
            assert not np.isnan(rho).any()  # a NaN robustness would be a silent wrong number


@FUZZ
@given(token_soup)
def test_token_soup_parses_or_is_refused(text):
    _check(text)


@FUZZ
@given(mutated())
def test_mutated_specs_parse_or_are_refused(text):
    _check(text)


@FUZZ
@given(st.text(max_size=30))
def test_any_text_parses_or_is_refused(text):
    _check(text)
