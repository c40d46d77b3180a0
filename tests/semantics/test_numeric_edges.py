"""Numbers at the edges: huge and tiny intervals and periods, overflow in a spec's arithmetic,
NumPy scalars, ragged and complex signals, time units in intervals (rtamt's rule), pickling of
plans and deep formulas, and explanations as mappings."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.errors import IntervalError, SignalValueError
from stlreward.logic import Interval, parse

X = {"x": np.array([1.0, -2.0, 3.0, 0.5])}


@pytest.mark.parametrize("semantics", ["classical", "filtering", "smooth"])
def test_a_bound_past_any_trace_is_the_unbounded_operator(semantics):
    huge = sr.robustness("F[0:1e20](x > 0)", X, semantics)
    np.testing.assert_array_equal(huge, sr.robustness("F(x > 0)", X, semantics))
    late = sr.robustness("F[1e20:1e21](x > 0)", X, semantics)  # beyond the trace: empty window
    np.testing.assert_array_equal(late, sr.robustness("F[10:11](x > 0)", X, semantics))


def test_a_tiny_period_does_not_overflow():
    shaper = sr.BHNR("G(F[0:1](x > 0))", dt=1e-300)
    rewards = shaper.rewards(X)
    np.testing.assert_array_equal(rewards, sr.BHNR("G(F(x > 0))").rewards(X))


@pytest.mark.parametrize("dt", [1e6, 1e9, 3.0])
def test_a_bound_that_is_no_whole_number_of_periods_is_refused(dt):
    with pytest.raises(IntervalError, match="not a whole number of sampling periods"):
        sr.robustness("F[0:2](x > 0)", X, dt=dt)


@settings(max_examples=200, deadline=None)
@given(steps=st.integers(0, 10**6), dt=st.floats(1e-6, 1e6))
def test_a_bound_of_whole_periods_is_that_many_steps(steps, dt):
    bound = steps * dt
    assert Interval(0, bound).steps(dt) == (0, steps)


def test_arithmetic_overflow_is_refused_like_exp_overflow():
    big = {"x": np.array([1e200, 1.0])}
    for spec in ("G(x * x < 1)", "G(x + x * 1e200 < 1)", "G(exp(x) < 1)"):
        with pytest.raises(SignalValueError, match="not a finite number at step 0"):
            sr.robustness(spec, big)
    # Short of overflow the value is the honest one.
    assert sr.robustness("G(x * x < 1)", {"x": np.array([1e100, 1.0])})[0] == pytest.approx(-1e200)


def test_numpy_scalars_are_numbers():
    for dt in (np.float32(0.5), np.float64(0.5), np.int64(1)):
        assert sr.compile_formula("F[0:1](x > 0)", "classical", dt).dt == float(dt)


def test_a_ragged_signal_is_the_package_error():
    with pytest.raises(SignalValueError, match="signal 'x' is not numeric"):
        sr.robustness("G(x < 1)", {"x": [[1.0, 2.0], [1.0]]})


def test_complex_signals_are_refused_by_both_bhnr_rewards():
    shaper = sr.BHNR("G(x < 1)")
    complex_signal = {"x": np.array([[1 + 1j, 2.0, 0.0]])}
    with pytest.raises(SignalValueError, match="complex"):
        shaper.sliding_rewards(complex_signal, 2)
    with pytest.raises(SignalValueError, match="complex"):
        shaper.rewards(complex_signal)


def test_a_unitless_bound_takes_the_other_bounds_unit_as_in_rtamt():
    assert parse("eventually[1:2000ms](x > 0)") == parse("eventually[1ms:2000ms](x > 0)")
    assert parse("eventually[100:200ms](x > 0)") == parse("eventually[0.1:0.2](x > 0)")
    assert parse("eventually[1s:2](x > 0)") == parse("eventually[1:2](x > 0)")


def test_units_in_an_interval_give_rtamts_value():
    rtamt = pytest.importorskip("rtamt")
    x = np.linspace(0, 1, 3000)
    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("x", "float")
    spec.declare_var("out", "float")
    spec.spec = "out = eventually[1:2000ms](x > 0.5)"
    spec.set_sampling_period(1, "ms", 0.1)
    spec.parse()
    expected = spec.evaluate({"time": list(range(3000)), "x": list(x)})[0][1]
    ours = sr.robustness("eventually[1:2000ms](x > 0.5)", {"x": x}, dt=0.001)[0]
    assert ours == pytest.approx(expected, abs=1e-12)


def test_plans_and_deep_formulas_pickle():
    plan = sr.compile_formula("G[0:2](x < 1) & F(x > 0)", "smooth")
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(plan))(X), plan(X))
    deep = parse(" & ".join(f"x < {i}" for i in range(5000)))
    assert pickle.loads(pickle.dumps(deep)) == deep
    nested = parse("G(" * 600 + "x > 0" + ")" * 600)
    assert pickle.loads(pickle.dumps(nested)) == nested


def test_an_explanation_is_a_mapping_of_subformula_texts():
    why = sr.explain("G(x < 1) & F(x > 0)", X)
    keys = list(why)
    assert keys == ["always(x < 1) and eventually(x > 0)", "always(x < 1)", "x < 1",
                    "eventually(x > 0)", "x > 0"]  # fmt: skip
    assert len(why) == 5
    assert "x < 1" in why
    assert "y < 1" not in why
    assert {key: value.tolist() for key, value in dict(why).items()} == {
        key: value.tolist() for key, value in why.traces().items()
    }
