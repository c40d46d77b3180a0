"""Tests of :func:`stlreward.shaping.scale_predicates` and the ``scales=`` option."""

from __future__ import annotations

import numpy as np
import pytest

import stlreward as sr
from stlreward.errors import FormulaError
from stlreward.shaping import PastWindowRobustness, scale_predicates


def test_each_predicate_is_divided_by_its_signals_scale():
    phi = sr.parse("G(abs(x) < 0.5 & F[0,2](theta > 0.1) & y < 1)")
    scaled = scale_predicates(phi, {"x": 2.0, "theta": 0.5})
    assert scaled == sr.parse("G(abs(x) / 2 < 0.25 & F[0,2](theta / 0.5 > 0.2) & y < 1)")
    assert scale_predicates(phi, {}) is phi


def test_scaled_classical_robustness_is_measured_in_ranges():
    rng = np.random.default_rng(0)
    signals = {"x": rng.normal(size=30), "theta": rng.normal(scale=0.1, size=30)}
    plain = sr.BHNR("G(abs(x) < 1 & abs(theta) < 0.1)", "classical")
    scaled = sr.BHNR(
        "G(abs(x) < 1 & abs(theta) < 0.1)", "classical", scales={"x": 2.4, "theta": 0.21}
    )
    margins = np.minimum((1 - np.abs(signals["x"])) / 2.4, (0.1 - np.abs(signals["theta"])) / 0.21)
    np.testing.assert_allclose(scaled.rewards(signals), margins, rtol=1e-12)
    assert not np.allclose(plain.rewards(signals), margins)


def test_filtering_rewards_do_not_change_with_scales():
    signals = {"x": np.linspace(-2, 2, 21)}
    plain = sr.BHNR("G(F[0,3](abs(x) < 1))")
    scaled = sr.BHNR("G(F[0,3](abs(x) < 1))", scales={"x": 3.0})
    np.testing.assert_array_equal(plain.rewards(signals), scaled.rewards(signals))


def test_baselines_take_scales_too():
    shaper = PastWindowRobustness("G(x < 1)", 3, "classical", scales={"x": 4.0})
    assert shaper.spec == sr.parse("G(x / 4 < 0.25)")


def test_a_predicate_mixing_scales_is_refused():
    with pytest.raises(
        FormulaError,
        match=r"'x \+ theta < 1' reads signals with different "
        r"scales \(theta: 0.21, x: 2.4\)",
    ):
        scale_predicates(sr.parse("G(x + theta < 1)"), {"x": 2.4, "theta": 0.21})
    # the same scale on both, or a signal without a scale, is fine
    assert scale_predicates(sr.parse("x - y < 1"), {"x": 2.0, "y": 2.0}) == sr.parse(
        "(x - y) / 2 < 0.5"
    )
    assert scale_predicates(sr.parse("x - y < 1"), {"x": 2.0}) == sr.parse("(x - y) / 2 < 0.5")


def test_bad_scales_are_refused_with_the_value():
    phi = sr.parse("G(x < 1)")
    for bad in (0, -1.0, float("inf"), "2", True):
        with pytest.raises(FormulaError, match=f"scale of signal 'x' must be a positive.*{bad!r}"):
            scale_predicates(phi, {"x": bad})  # type: ignore[dict-item]
    with pytest.raises(FormulaError, match=r"signal 'z', which the spec does not read \(it reads"):
        scale_predicates(phi, {"z": 1.0})
