"""Bad input to the engine gets the package's own errors, naming the problem and where it is."""

from __future__ import annotations

import math

import numpy as np
import pytest

import stlreward as sr
from stlreward.errors import (
    FormulaError,
    IntervalError,
    MissingSignalError,
    SemanticsError,
    SignalShapeError,
    SignalValueError,
    STLError,
)


def test_missing_signal_is_named() -> None:
    with pytest.raises(MissingSignalError, match=r"signal 'y', which was not given \(given: 'x'\)"):
        sr.robustness("x > 0 and y > 0", {"x": np.zeros(3)})


def test_shape_mismatch_lists_the_shapes() -> None:
    with pytest.raises(SignalShapeError, match=r"x: \(3,\), y: \(4,\)"):
        sr.robustness("x > y", {"x": np.zeros(3), "y": np.zeros(4)})
    with pytest.raises(SignalShapeError, match=r"x: \(2, 3\), y: \(3,\)"):
        sr.robustness("x > y", {"x": np.zeros((2, 3)), "y": np.zeros(3)})


@pytest.mark.parametrize(
    ("bad", "name"), [(math.nan, "nan"), (math.inf, "inf"), (-math.inf, "-inf")]
)
def test_nan_and_inf_name_the_step(bad: float, name: str) -> None:
    x = np.zeros(10)
    x[7] = bad
    with pytest.raises(SignalValueError, match=rf"signal 'x' has {name} at step 7$"):
        sr.robustness("G(x > 0)", {"x": x})


def test_nan_in_a_batch_names_the_item_and_component() -> None:
    pos = np.zeros((2, 5, 3))
    pos[1, 4, 2] = math.nan
    with pytest.raises(SignalValueError, match=r"at step 4 of batch item \(1,\), component 2"):
        sr.robustness("norm(pos) < 1", {"pos": pos})


def test_huge_finite_values_are_not_mistaken_for_infinity() -> None:
    x = np.full(4, 1e308)
    np.testing.assert_array_equal(sr.robustness("x > 0", {"x": x}), x)


def test_non_numeric_signal() -> None:
    with pytest.raises(SignalValueError, match="signal 'x' is not numeric"):
        sr.robustness("x > 0", {"x": ["a", "b"]})
    with pytest.raises(SignalValueError, match="mapping of names to arrays"):
        sr.robustness("x > 0", [1, 2, 3])  # type: ignore[arg-type]


def test_empty_and_scalar_signals() -> None:
    with pytest.raises(SignalShapeError, match="no samples"):
        sr.robustness("x > 0", {"x": np.zeros(0)})
    with pytest.raises(SignalShapeError, match="received a scalar"):
        sr.robustness("x > 0", {"x": 1.0})
    with pytest.raises(SignalShapeError, match="reads no signal"):
        sr.robustness("1 > 0", {})


def test_vector_misuse() -> None:
    with pytest.raises(FormulaError, match="'pos' is used both as a vector .* such as norm"):
        sr.robustness(
            "norm(pos) > 0 and pos - goal > 0", {"pos": np.zeros((3, 2)), "goal": np.zeros((3, 2))}
        )
    with pytest.raises(SignalShapeError, match=r"used as a vector .* received shape \(3,\)"):
        sr.robustness("norm(v) > 0", {"v": np.zeros(3)})
    with pytest.raises(SignalShapeError, match="component 5 of a vector with 2 components"):
        sr.robustness("v[5] > 0", {"v": np.zeros((3, 2))})
    with pytest.raises(SignalShapeError, match="cannot combine the operands of 'a - b'"):
        sr.robustness("norm(a - b) > 0", {"a": np.zeros((3, 2)), "b": np.zeros((3, 3))})
    with pytest.raises(FormulaError, match="norm\\(\\) takes a vector expression"):
        sr.compile_formula("norm(v[0]) > 0")


def test_arithmetic_that_is_not_finite_names_the_step() -> None:
    with pytest.raises(SignalValueError, match="'x / y' is not a finite number at step 2"):
        sr.robustness("x / y > 0", {"x": np.ones(4), "y": np.array([1.0, 2.0, 0.0, 1.0])})
    with pytest.raises(SignalValueError, match="'sqrt\\(x\\)' is not a finite number at step 1"):
        sr.robustness("sqrt(x) > 0", {"x": np.array([1.0, -1.0])})


def test_unknown_semantics() -> None:
    with pytest.raises(SemanticsError, match="unknown semantics 'fuzzy'"):
        sr.robustness("x > 0", {"x": np.zeros(2)}, semantics="fuzzy")
    with pytest.raises(SemanticsError, match="positive, finite temperature"):
        sr.Smooth(0.0)
    with pytest.raises(SemanticsError, match="must be callable"):
        sr.Algebra(max, min, 1, 0, negate="minus")  # type: ignore[arg-type]


def test_bad_dt_and_intervals_off_the_sampling_grid() -> None:
    with pytest.raises(FormulaError, match="dt must be a positive"):
        sr.robustness("x > 0", {"x": np.zeros(2)}, dt=0)
    with pytest.raises(
        IntervalError, match=r"bound 0.015 .* not a whole number of sampling periods"
    ):
        sr.robustness("F[0, 0.015](x > 0)", {"x": np.zeros(2)}, dt=0.01)
    # a bound within rounding of the grid is fine: 0.3 / 0.1 = 2.9999999999999996
    sr.robustness("F[0, 0.3](x > 0)", {"x": np.zeros(5)}, dt=0.1)


def test_every_error_is_an_stl_error_and_a_value_error() -> None:
    for error in (
        MissingSignalError,
        SignalShapeError,
        SignalValueError,
        FormulaError,
        SemanticsError,
    ):
        assert issubclass(error, STLError)
        assert issubclass(error, ValueError)


def test_bhnr_refuses_specs_without_an_unbounded_outer_operator() -> None:
    for spec in ("F[0,5](x > 0)", "x > 0", "G(x > 0) and F(x > 0)"):
        with pytest.raises(FormulaError, match="Definition 5"):
            sr.BHNR(spec)
