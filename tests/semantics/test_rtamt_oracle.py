"""Classical robustness equals rtamt 0.4.10's offline discrete-time monitor, exactly, ±inf included.

rtamt is the reference that design.md names; `str(phi)` is rtamt syntax, so the same text goes
to both tools.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import stlreward as sr
from tests.strategies import SIGNAL_NAMES, formulas, traces

rtamt = pytest.importorskip("rtamt")
logging.getLogger().setLevel(logging.ERROR)  # rtamt logs a warning per undeclared variable


def rtamt_robustness(spec_text: str, trace: dict[str, np.ndarray]) -> np.ndarray:
    spec = rtamt.StlDiscreteTimeOfflineSpecification()
    for name in SIGNAL_NAMES:
        spec.declare_var(name, "float")
    spec.spec = spec_text
    spec.parse()
    length = len(trace[SIGNAL_NAMES[0]])
    dataset = {"time": list(range(length))}
    dataset.update({name: trace[name].tolist() for name in SIGNAL_NAMES})
    return np.array([value for _, value in spec.evaluate(dataset)], dtype=float)


def assert_same(ours: np.ndarray, theirs: np.ndarray) -> None:
    # Exact: same floats, same infinities. (-0.0 == 0.0 is fine.)
    np.testing.assert_array_equal(ours, theirs)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# rtamt 0.4.10 fails on one-sample traces (UnboundLocalError in evaluate), so T >= 2 here.
@given(phi=formulas(), trace=traces(min_length=2))
def test_classical_equals_rtamt(phi: sr.Formula, trace: dict[str, np.ndarray]) -> None:
    assert_same(sr.robustness(phi, trace), rtamt_robustness(str(phi), trace))


@pytest.mark.parametrize(
    "spec",
    [
        "always((a<0.5) and eventually[0:10](b>0.1))",
        "a > 0 until[1:3] b > 0",
        "(a >= 0) until (b >= 0.5)",
        "not eventually[2:4] (a == b)",
        "always[1:2] (a > 0 implies eventually[0:1] b < 0)",
        "a>0 and b>0 or c>0",
        "a>0 or b>0 and c>0",
        "always a>0 until b>0",
        "a>0 implies b>0 implies c>0",
        "not a>0 until b>0 and c > 0",
        "abs(a - b) * 2 - c >= -0.5",
    ],
)
def test_pasted_rtamt_specs_keep_their_meaning(spec: str) -> None:
    """Unparenthesised specs parse with rtamt's precedence and associativity."""
    rng = np.random.default_rng(7)
    for length in (2, 3, 12):
        trace = {name: rng.normal(size=length) for name in SIGNAL_NAMES}
        assert_same(sr.robustness(spec, trace), rtamt_robustness(spec, trace))


def test_long_trace_with_wide_windows() -> None:
    rng = np.random.default_rng(3)
    trace = {name: rng.normal(size=300) for name in SIGNAL_NAMES}
    spec = "always[0:40]((a < 1) or eventually[5:60](b > 1.5)) until[0:30] (c > 2)"
    assert_same(sr.robustness(spec, trace), rtamt_robustness(spec, trace))
