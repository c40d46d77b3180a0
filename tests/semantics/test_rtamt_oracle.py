"""Classical robustness equals rtamt 0.4.10's offline discrete-time monitor, exactly, ±inf included.

rtamt is the reference that docs/design.md names; `str(phi)` is rtamt syntax, so the same text goes
to both tools. Three kinds of cases: rtamt's own test vectors (tests/semantics/rtamt_cases.py),
random formulas over the whole language, and random unparenthesised texts (precedence).
"""

from __future__ import annotations

import logging
import traceback

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

import stlreward as sr
from tests.semantics.rtamt_cases import CASES
from tests.strategies import SIGNAL_NAMES, formulas, traces

rtamt = pytest.importorskip("rtamt")
logging.getLogger().setLevel(logging.ERROR)  # rtamt logs a warning per undeclared variable


def rtamt_robustness(spec_text: str, trace: dict[str, np.ndarray]) -> np.ndarray:
    spec = rtamt.StlDiscreteTimeOfflineSpecification()
    for name in trace:
        spec.declare_var(name, "float")
    # rtamt 0.4.10's parser refuses a top-level comparison with a difference on one side
    # ("a < b - 1": "Attempting full context ERROR", an ANTLR ambiguity it treats as fatal);
    # the same formula in parentheses parses, and parentheses change no formula.
    spec.spec = f"({spec_text})"
    spec.parse()
    length = len(next(iter(trace.values())))
    dataset = {"time": list(range(length))}
    dataset.update({name: list(map(float, values)) for name, values in trace.items()})
    try:
        out = np.array([value for _, value in spec.evaluate(dataset)], dtype=float)
    except IndexError as error:
        # rtamt 0.4.10's unbounded until indexes past the output of its right operand when
        # that is a bounded future operator reaching beyond the trace (e.g. "a until
        # eventually[0:2] a" on 2 samples): no value to compare there; any other crash is news.
        if traceback.extract_tb(error.__traceback__)[-1].name != "visitUntil":
            raise
        assume(False)
    # rtamt's iff/xor of two equal infinities is inf - inf = NaN (stlreward: 0), which its
    # Python min/max then spread depending on operand order: no value to compare there.
    if any(np.isnan(v).any() for v in spec.ast.offline_results.values()):
        assume(False)
    return out


@pytest.mark.parametrize(("test", "spec", "signals", "expected"), CASES, ids=lambda v: str(v))
def test_rtamt_own_cases(test: str, spec: str, signals: dict, expected: list) -> None:
    trace = {name: np.array(values) for name, values in signals.items()}
    ours = sr.robustness(spec, trace or {"time": np.arange(len(expected))})
    if "exp(" in spec:  # NumPy's vectorised exp may round the last bit unlike Python's math.exp
        np.testing.assert_allclose(ours, expected, rtol=1e-15)
    else:
        assert_same(ours, np.array(expected))
    assert_same(rtamt_robustness(spec, trace or {"x": np.zeros(len(expected))}), expected)


def assert_same(ours: np.ndarray, theirs: np.ndarray) -> None:
    # Exact: same floats, same infinities. (-0.0 == 0.0 is fine.)
    np.testing.assert_array_equal(ours, theirs)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# rtamt 0.4.10 fails on one-sample traces (UnboundLocalError in evaluate), so T >= 2 here.
@given(phi=formulas(), trace=traces(min_length=2))
@example(phi=sr.parse("a < a - 0"), trace={"a": np.array([0.0, 1.0])})  # rtamt's parser, above
def test_classical_equals_rtamt(phi: sr.Formula, trace: dict[str, np.ndarray]) -> None:
    assert_same(sr.robustness(phi, trace), rtamt_robustness(str(phi), trace))


_PREFIXES = [
    "not ",
    "always ",
    "eventually[0:2] ",
    "historically ",
    "once[1:2] ",
    "prev ",
    "next ",
    "s_prev ",
    "s_next ",
    "G ",
    "H[0:1] ",
    "O ",
    "X ",
    "Y ",
    "sY ",
]
_ATOMS = [
    "a",
    "b",
    "c",
    "a > 0.5",
    "b <= c",
    "a + b",
    "2 * c < a",
    "rise(a)",
    "fall(b > 0)",
    "a !== b",
    "(a and b)",
    "-1",
    "abs(a - c)",
]
_INFIXES = [
    "and",
    "or",
    "implies",
    "->",
    "iff",
    "<->",
    "xor",
    "until",
    "until[0:2]",
    "since",
    "since[1:3]",
    "&",
    "|",
    "U",
    "S[0:1]",
]


@st.composite
def flat_specs(draw: st.DrawFn) -> str:
    """Operands (prefixed atoms) joined by binary operators, with no parentheses to help."""
    count = draw(st.integers(1, 5))
    operands = [
        "".join(draw(st.lists(st.sampled_from(_PREFIXES), max_size=2)))
        + draw(st.sampled_from(_ATOMS))
        for _ in range(count)
    ]
    text = operands[0]
    for operand in operands[1:]:
        text += f" {draw(st.sampled_from(_INFIXES))} {operand}"
    return text


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=flat_specs(), trace=traces(min_length=2))
@example(  # rtamt crashes on it (see rtamt_robustness): found by this test in CI
    spec="a and a until eventually[0:2] a",
    trace={name: np.array([-2.0, -2.0]) for name in SIGNAL_NAMES},
)
def test_unparenthesised_specs_mean_what_rtamt_reads(spec: str, trace: dict) -> None:
    """Precedence and associativity of every operator, against rtamt's own parser."""
    assert_same(sr.robustness(spec, trace), rtamt_robustness(spec, trace))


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
        "historically[1:3] a > 0 -> once b < 0 since c > 0",
        "a xor b iff c implies a or b and c",
        "a iff b xor c",
        "a since b until c",
        "a until b since c and b",
        "always(a) and prev b or s_next c",
        "not rise(a) -> fall(b > 0) iff a !== c",
        "once[0:2] a - b",
        "historically a + 1",
        "prev prev a > 0 until[1:2] next c",
        "a",
        "0.5",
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


def test_long_trace_with_wide_past_windows() -> None:
    """Past windows wide enough for the O(T) kernels' long-trace path."""
    rng = np.random.default_rng(4)
    trace = {name: rng.normal(size=600) for name in SIGNAL_NAMES}
    spec = "historically[0:40]((a < 1) or once[5:60](b > 1.5)) since[0:30] (c > 2)"
    assert_same(sr.robustness(spec, trace), rtamt_robustness(spec, trace))
