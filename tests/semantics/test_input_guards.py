"""Input guards of the semantics: complex signals, dt outside the cache."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import stlreward as sr
from stlreward.errors import FormulaError, SemanticsError, SignalValueError
from stlreward.semantics import compile_formula


def test_complex_signals_are_refused_not_cast():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # NumPy's ComplexWarning must not be the only sign
        with pytest.raises(SignalValueError, match="signal 'x' is complex"):
            sr.robustness("G(x < 1)", {"x": np.array([0.5 + 2j, 0.1])})


@pytest.mark.parametrize("bad", [True, False, 0, -1.0, float("nan"), float("inf"), "1"])
def test_dt_is_checked_whatever_was_compiled_before(bad):
    compile_formula("G[0, 2](x < 1)", dt=1)  # fills the cache for dt == 1 == True
    with pytest.raises(FormulaError, match="dt must be a positive, finite number"):
        compile_formula("G[0, 2](x < 1)", dt=bad)


def _boom(*args):
    raise RuntimeError("boom")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (dict(oplus=_boom), "oplus raised RuntimeError: boom"),
        (dict(negate=_boom), "negate raised RuntimeError: boom"),
        (dict(oplus=lambda a, b: np.zeros(3)), r"oplus returned shape \(3,\) for arguments"),
        (dict(oplus=lambda a, b: "a"), "oplus returned 'a', not numbers"),
        (dict(negate=lambda v: v * 1j), "negate returned complex values"),
        (dict(predicate=lambda m, strict: m[:2]), r"predicate returned shape \(2,\)"),
    ],
)
def test_an_algebra_operator_that_fails_is_a_semantics_error(options, message):
    arguments = dict(
        oplus=np.maximum, otimes=np.minimum, top=np.inf, bottom=-np.inf, negate=np.negative
    )
    arguments.update(options)
    algebra = sr.Algebra(**arguments, name="mine")
    signals = {"a": np.linspace(-1, 1, 6), "b": np.linspace(1, -1, 6)}
    with pytest.raises(SemanticsError, match=f"algebra 'mine': {message}"):
        sr.robustness("!(a > 0) | F[0, 2](b > 0)", signals, semantics=algebra)


def test_a_checked_elementwise_algebra_matches_the_classical_one():
    algebra = sr.Algebra(
        lambda a, b: np.maximum(a, b), lambda a, b: np.minimum(a, b), np.inf, -np.inf, lambda v: -v
    )
    signals = {"a": np.sin(np.arange(9.0)), "b": np.cos(np.arange(9.0))}
    spec = "G[0, 3](a > 0 -> F[1, 2](b > 0.1)) | (a < 0.5 U b > 0)"
    np.testing.assert_array_equal(
        sr.robustness(spec, signals, semantics=algebra), sr.robustness(spec, signals)
    )
