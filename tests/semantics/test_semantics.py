"""The semantics against their definitions (a naive reference), and their algebraic properties."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.logic import Always, Eventually, Not, Until
from tests.semantics import reference
from tests.strategies import SIGNAL_NAMES, formulas, formulas_under, traces

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# max/min with iff and xor built from them (classical's iff/xor are rtamt's -|a-b| and |a-b|).
LATTICE = sr.Algebra(np.maximum, np.minimum, math.inf, -math.inf, np.negative, distributive=True)
ALL_SEMANTICS = ["classical", "filtering", "smooth", "agm", "cumulative"]


@SETTINGS
@given(phi=formulas(), trace=traces())
def test_classical_matches_the_definition(phi: sr.Formula, trace: dict) -> None:
    np.testing.assert_array_equal(
        sr.robustness(phi, trace), reference.evaluate_all(phi, trace, reference.CLASSICAL)
    )


@SETTINGS
@given(phi=formulas(), trace=traces())
def test_filtering_matches_the_definition_and_stays_in_unit_interval(
    phi: sr.Formula, trace: dict
) -> None:
    ours = sr.robustness(phi, trace, semantics="filtering")
    np.testing.assert_allclose(
        ours, reference.evaluate_all(phi, trace, reference.FILTERING), rtol=1e-9, atol=1e-12
    )
    assert np.all((ours >= 0) & (ours <= 1))


@SETTINGS
@given(
    phi=formulas(max_leaves=4), trace=traces(max_length=10), temperature=st.sampled_from([0.1, 1.0])
)
def test_smooth_matches_the_definition(phi: sr.Formula, trace: dict, temperature: float) -> None:
    ours = sr.robustness(phi, trace, semantics=sr.Smooth(temperature))
    np.testing.assert_allclose(
        ours,
        reference.evaluate_all(phi, trace, reference.smooth(temperature)),
        rtol=1e-9,
        atol=1e-9,
    )


@SETTINGS
@given(phi=formulas(), trace=traces())
def test_lattice_algebra_matches_the_definition(phi: sr.Formula, trace: dict) -> None:
    np.testing.assert_array_equal(
        sr.robustness(phi, trace, LATTICE), reference.evaluate_all(phi, trace, reference.LATTICE)
    )


@SETTINGS
@given(phi=formulas(), trace=traces())
def test_smooth_tends_to_classical(phi: sr.Formula, trace: dict) -> None:
    """To max/min, that is: to classical except in iff/xor, where it tends to the lattice form."""
    classical = sr.robustness(phi, trace, LATTICE)
    smooth = sr.robustness(phi, trace, semantics=sr.Smooth(1e-6))
    finite = np.isfinite(classical)
    np.testing.assert_array_equal(smooth[~finite], classical[~finite])
    np.testing.assert_allclose(smooth[finite], classical[finite], atol=1e-3)


@pytest.mark.parametrize("temperature", [0.05, 2.0, 1e-3])
def test_the_smooth_algebras_name_selects_it_at_its_temperature(temperature: float) -> None:
    algebra = sr.Smooth(temperature)
    trace = {"x": np.array([0.3, -0.1, 0.2]), "y": np.array([1.0, 0.0, -1.0])}
    by_name = sr.robustness("G(x > 0 & y < 0.5)", trace, semantics=algebra.name)
    np.testing.assert_array_equal(by_name, sr.robustness("G(x > 0 & y < 0.5)", trace, algebra))


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("smooth(temperature=abc)", "temperature must be a number, received 'abc'"),
        ("smooth(temperature=-1)", "positive, finite temperature, received -1.0"),
        ("smooth(temp=1)", "unknown semantics"),
    ],
)
def test_a_bad_smooth_name_is_refused_naming_it(name: str, message: str) -> None:
    with pytest.raises(sr.errors.SemanticsError, match=re.escape(message)):
        sr.robustness("x > 0", {"x": np.zeros(2)}, semantics=name)


@SETTINGS
@given(trace=traces(), semantics=st.sampled_from(ALL_SEMANTICS), data=st.data())
def test_double_negation(trace: dict, semantics: str, data) -> None:
    phi = data.draw(formulas_under(semantics))
    np.testing.assert_allclose(
        sr.robustness(Not(Not(phi)), trace, semantics),
        sr.robustness(phi, trace, semantics),
        rtol=1e-12,
        atol=1e-12,
    )


@SETTINGS
@given(phi=formulas(), trace=traces(), interval=st.sampled_from([None, (0, 2), (1, 3), (4, 4)]))
def test_always_is_not_eventually_not_under_classical(
    phi: sr.Formula, trace: dict, interval
) -> None:
    np.testing.assert_array_equal(
        sr.robustness(sr.G(phi, interval), trace),
        sr.robustness(~sr.F(~phi, interval), trace),
    )


@SETTINGS
@given(
    trace=traces(),
    # not AGM: a conjunction with true (1) is not the identity there
    semantics=st.sampled_from(["classical", "filtering", "smooth", "cumulative"]),
    data=st.data(),
)
def test_eventually_is_true_until(trace: dict, semantics: str, data) -> None:
    phi = data.draw(formulas_under(semantics))
    for interval in (sr.Interval(), sr.Interval(1, 3)):
        np.testing.assert_allclose(
            sr.robustness(Eventually(phi, interval), trace, semantics),
            sr.robustness(Until(sr.logic.TRUE, phi, interval), trace, semantics),
            rtol=1e-12,
            atol=1e-12,
        )


@SETTINGS
@given(
    batch=st.integers(1, 4).flatmap(
        lambda b: st.lists(traces(min_length=6, max_length=6), min_size=b, max_size=b)
    ),
    semantics=st.sampled_from(ALL_SEMANTICS),
    data=st.data(),
)
def test_batch_equals_loop(batch: list[dict], semantics: str, data) -> None:
    phi = data.draw(formulas_under(semantics))
    stacked = {name: np.stack([trace[name] for trace in batch]) for name in SIGNAL_NAMES}
    together = sr.robustness(phi, stacked, semantics)
    assert together.shape == (len(batch), 6)
    for row, trace in zip(together, batch, strict=True):
        np.testing.assert_array_equal(row, sr.robustness(phi, trace, semantics))


def test_two_batch_axes() -> None:
    rng = np.random.default_rng(0)
    trace = {name: rng.normal(size=(2, 3, 9)) for name in SIGNAL_NAMES}
    together = sr.robustness("always[0:3](a > 0 or b < c) until[1:4] (c > 1)", trace)
    assert together.shape == (2, 3, 9)
    for i in range(2):
        for j in range(3):
            alone = {name: trace[name][i, j] for name in SIGNAL_NAMES}
            np.testing.assert_array_equal(
                together[i, j],
                sr.robustness("always[0:3](a > 0 or b < c) until[1:4] (c > 1)", alone),
            )


@SETTINGS
@given(trace=traces(min_length=2), semantics=st.sampled_from(ALL_SEMANTICS), data=st.data())
def test_value_at_t_only_sees_the_suffix(trace: dict, semantics: str, data) -> None:
    """ρ(φ, x[i:j], t) = ρ(φ, x[t:j], t): the future fragment never looks back."""
    phi = data.draw(formulas_under(semantics, future_only=True))
    length = len(trace["a"])
    i = data.draw(st.integers(0, length - 1))
    j = data.draw(st.integers(i + 1, length))
    t = data.draw(st.integers(i, j - 1))
    window = {name: values[i:j] for name, values in trace.items()}
    suffix = {name: values[t:j] for name, values in trace.items()}
    assert not sr.compile_formula(phi, semantics).looks_back
    whole = sr.robustness(phi, window, semantics)[t - i]
    alone = sr.robustness(phi, suffix, semantics)[0]
    if semantics == "classical":
        assert whole == alone or (math.isnan(whole) and math.isnan(alone))
    else:
        assert whole == pytest.approx(alone, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("G(F[0,2](a > 0) until b < 1)", False),
        ("next a > 0 iff a xor b > 1", False),
        ("G(a > 0 -> O[0,2](b > 0))", True),
        ("F(H(a > 0))", True),
        ("a > 0 since[1,3] b > 0", True),
        ("G(prev(a > 0))", True),
        ("F(rise(a > 0))", True),
        ("fall(a > 0) or b > 0", True),
    ],
)
def test_a_formula_looks_back_exactly_when_it_has_a_past_operator(
    text: str, expected: bool
) -> None:
    assert sr.compile_formula(text, "classical").looks_back is expected


@SETTINGS
@given(phi=formulas(max_leaves=4), trace=traces(max_length=10))
def test_user_algebra_reproduces_max_min(phi: sr.Formula, trace: dict) -> None:
    """An Algebra built from plain Python callables goes through the generic kernels."""
    algebra = sr.Algebra(
        oplus=lambda a, b: np.maximum(a, b),
        otimes=lambda a, b: np.minimum(a, b),
        top=math.inf,
        bottom=-math.inf,
        negate=lambda v: -v,
        distributive=True,
    )
    non_distributive = sr.Algebra(
        lambda a, b: np.maximum(a, b),
        lambda a, b: np.minimum(a, b),
        math.inf,
        -math.inf,
        lambda v: -v,
    )
    expected = sr.robustness(phi, trace, LATTICE)
    np.testing.assert_array_equal(sr.robustness(phi, trace, algebra), expected)
    np.testing.assert_array_equal(sr.robustness(phi, trace, non_distributive), expected)


def test_filtering_by_hand() -> None:
    x = np.array([1.0, -1.0, 1.0, 1.0])
    # predicate: [1, 0, 1, 1]; F over the rest of the trace is the mean of what remains
    np.testing.assert_allclose(
        sr.robustness("F(x > 0)", {"x": x}, "filtering"), [0.75, 2 / 3, 1, 1]
    )
    np.testing.assert_allclose(sr.robustness("G(x > 0)", {"x": x}, "filtering"), [0, 0, 1, 1])
    np.testing.assert_allclose(
        sr.robustness("F[1,2](x > 0)", {"x": x}, "filtering"), [0.5, 1, 1, 0]
    )
    # strict vs non-strict: 0 > 0 fails, 0 >= 0 holds
    zero = {"x": np.zeros(2)}
    np.testing.assert_array_equal(sr.robustness("x > 0", zero, "filtering"), [0, 0])
    np.testing.assert_array_equal(sr.robustness("x >= 0", zero, "filtering"), [1, 1])
    # until: mean over τ of ψ(τ)·Π φ(k<τ); φ = [1,1,0,1], ψ = [0,0,1,1]
    trace = {"p": np.array([1.0, 1.0, -1.0, 1.0]), "q": np.array([-1.0, -1.0, 1.0, 1.0])}
    np.testing.assert_allclose(
        sr.robustness("(p > 0) until (q > 0)", trace, "filtering"), [1 / 4, 1 / 3, 1 / 2, 1]
    )


def test_paper_example_1() -> None:
    """x(t) = sin(2πt) sampled every 0.125 (paper, Example 1), over two periods.

    G(x >= -1) holds: its robustness is 0 (reached at the samples where x = -1) and its filtering
    value is 1. The paper also says F(G[0,1](x >= 0)) holds; it does not: a window of length 1
    spans 9 samples, a whole period, so it always holds a sample with x < 0. The classical value
    is the largest window minimum, sin(2π·15/8) = -√2/2 at the last, clipped window.
    """
    t = np.arange(16) * 0.125
    x = {"x": np.sin(2 * np.pi * t)}
    assert sr.robustness("G(x >= -1)", x, dt=0.125)[0] == 0.0
    assert sr.robustness("G(x >= -1)", x, "filtering", dt=0.125)[0] == 1.0
    fg = sr.robustness("F(G[0,1](x >= 0))", x, dt=0.125)[0]
    assert fg == pytest.approx(-math.sqrt(2) / 2, abs=1e-12)
    assert sr.robustness("F(G[0,1](x >= 0))", x, "filtering", dt=0.125)[0] == 0.0
    # A half-period window does hold somewhere: from t = 0, samples 0 … 0.5 are all >= 0.
    assert sr.robustness("G[0,0.5](x >= 0)", x, dt=0.125)[0] == 0.0


def test_vector_signals_norm_and_components() -> None:
    pos = np.array([[0.0, 0.0, 1.0], [3.0, 4.0, 1.0]])
    goal = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    rho = sr.robustness("norm(pos - goal) <= 0.05", {"pos": pos, "goal": goal})
    np.testing.assert_allclose(rho, [0.05, 0.05 - 5.0])
    rho = sr.robustness("pos[1] > 2 * pos[0]", {"pos": pos})
    np.testing.assert_allclose(rho, [0.0, -2.0])
    batched = {"pos": np.stack([pos, pos[::-1]]), "goal": np.stack([goal, goal])}
    np.testing.assert_allclose(
        sr.robustness("norm(pos - goal) <= 0.05", batched), [[0.05, -4.95], [-4.95, 0.05]]
    )


def test_units_deg_and_deg_per_second() -> None:
    theta = {"theta": np.array([0.0, math.radians(3)])}
    np.testing.assert_allclose(
        sr.robustness("abs(theta) < 2 deg", theta), [math.radians(2), -math.radians(1)]
    )
    np.testing.assert_allclose(
        sr.robustness("theta <= 5 deg/s", theta), [math.radians(5), math.radians(2)]
    )


def test_intervals_in_time_units() -> None:
    x = {"x": np.array([0.0, 0.0, 0.0, 5.0, 0.0])}
    # [0, 0.06] at dt 0.02 is steps 0..3
    np.testing.assert_array_equal(sr.robustness("F[0,0.06](x > 1)", x, dt=0.02), [4, 4, 4, 4, -1])
    np.testing.assert_array_equal(sr.robustness("F[0,0.06](x > 1)", x, dt=0.03), [-1, 4, 4, 4, -1])
    assert Always(sr.parse("x > 1"), sr.Interval(0, 0.06)) == sr.parse("G[0:60ms](x > 1)")


def test_constant_formulas() -> None:
    x = {"x": np.zeros(3)}
    np.testing.assert_array_equal(sr.robustness("true", x), [math.inf] * 3)
    np.testing.assert_array_equal(sr.robustness("false or 1 > 2", x), [-1, -1, -1])
    np.testing.assert_array_equal(sr.robustness("1 > 2", x, "filtering"), [0, 0, 0])


@pytest.mark.parametrize("semantics", ["classical", "filtering"])
def test_deep_and_long_formulas_evaluate(semantics: str) -> None:
    """A 3000-term `and` chain and 5000 nested G evaluate, no RecursionError."""
    x = {"x": np.arange(5.0)}
    chain = sr.parse(" and ".join(f"x > {i}" for i in range(3000)))
    # min (classical) and product (filtering, 0/1 values) of the chain: its last term decides
    np.testing.assert_array_equal(
        sr.robustness(chain, x, semantics), sr.robustness("x > 2999", x, semantics)
    )
    deep = sr.parse("G(" * 5000 + "x < 1" + ")" * 5000)
    np.testing.assert_array_equal(
        sr.robustness(deep, x, semantics), sr.robustness("G(x < 1)", x, semantics)
    )
