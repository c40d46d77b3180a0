"""sr.explain: every sub-formula's trace is its own robustness; binding operands."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.errors import FormulaError
from stlreward.logic import And, Or
from tests.strategies import classic_formulas, formulas_under, traces

SETTINGS = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
ALL_SEMANTICS = ["classical", "filtering", "smooth", "agm", "cumulative"]
LUKASIEWICZ = sr.Algebra(
    oplus=lambda a, b: np.minimum(1.0, a + b),
    otimes=lambda a, b: np.maximum(0.0, a + b - 1.0),
    top=1.0,
    bottom=0.0,
    negate=lambda v: 1.0 - v,
    predicate=lambda margin, strict: np.clip(0.5 + margin, 0.0, 1.0),
    name="lukasiewicz",
)


@SETTINGS
@given(
    trace=traces(),
    semantics=st.sampled_from(ALL_SEMANTICS),
    future_only=st.booleans(),
    data=st.data(),
)
def test_every_subformula_trace_is_its_robustness_alone(
    trace: dict, semantics: str, future_only: bool, data: st.DataObject
) -> None:
    phi = data.draw(formulas_under(semantics, future_only))
    why = sr.explain(phi, trace, semantics=semantics, dt=1.0)
    np.testing.assert_array_equal(why.robustness, sr.robustness(phi, trace, semantics))
    for path, sub in why.subformulas():
        alone = sr.robustness(sub, trace, semantics)
        np.testing.assert_array_equal(why[path], alone)
        np.testing.assert_array_equal(why[sub], alone)
        np.testing.assert_array_equal(why[str(sub)], alone)


@SETTINGS
@given(trace=traces(), phi=classic_formulas())
def test_user_algebra_subformulas(trace: dict, phi: sr.Formula) -> None:
    why = sr.explain(phi, trace, semantics=LUKASIEWICZ)
    for path, sub in why.subformulas():
        np.testing.assert_array_equal(why[path], sr.robustness(sub, trace, LUKASIEWICZ))


@st.composite
def chains(draw: st.DrawFn) -> sr.Formula:
    """An and-chain or or-chain of 2 to 5 operands, nested in any shape."""
    connective = draw(st.sampled_from([And, Or]))
    operands = draw(st.lists(classic_formulas(max_leaves=3), min_size=2, max_size=5))
    while len(operands) > 1:
        i = draw(st.integers(0, len(operands) - 2))
        operands[i : i + 2] = [connective(operands[i], operands[i + 1])]
    return operands[0]


@SETTINGS
@given(trace=traces(), phi=chains(), batch=st.integers(1, 3))
def test_binding_is_the_argmin_or_argmax_under_classical(
    trace: dict, phi: sr.Formula, batch: int
) -> None:
    stacked = {name: np.stack([np.roll(v, k) for k in range(batch)]) for name, v in trace.items()}
    why = sr.explain(phi, stacked)
    operands = why.operands(())
    values = np.stack([sr.robustness(text, stacked) for text in operands])
    decided = (np.argmin if isinstance(phi, And) else np.argmax)(values, axis=0)
    binding = why.binding(())
    assert binding.shape == (batch, len(trace["a"]))
    np.testing.assert_array_equal(binding, decided)
    expected: dict[str, np.ndarray] = {}
    for index, text in enumerate(operands):  # equal operands share one entry
        expected[text] = expected.get(text, 0.0) + np.mean(decided == index, axis=-1)
    shares = why.binding_share(())
    assert list(shares) == list(expected)
    for text, share in shares.items():
        np.testing.assert_allclose(share, expected[text])
    np.testing.assert_allclose(sum(shares.values()), np.ones(batch))


def test_binding_where_operands_combine() -> None:
    signals = {"x": np.array([0.0, 0.2, 0.5, 1.0]), "y": np.array([1.0, 0.0, 0.0, 1.0])}
    phi = "eventually[0:1](x > 0.1) and eventually[0:3](y > 0.5)"
    why = sr.explain(phi, signals, semantics="filtering")
    # F[0:1] is (0.5, 1, 1, 1); F[0:3] is (0.5, 1/3, 0.5, 1): products equal neither at step 0,
    # 2; the left side is 1 at steps 1 and 3 (ties go left)
    assert why.binding(()).tolist() == [-1, 1, 1, 0]
    shares = why.binding_share(())
    assert list(shares) == list(why.operands(()))
    assert [float(v) for v in shares.values()] == [0.25, 0.5]
    smooth = sr.explain("(x > 0.1) or (y > 0.5)", signals, semantics="smooth")
    assert (smooth.binding(()) == -1).all()  # log-sum-exp is no operand's value


def test_cumulative_reads_out_each_subformula() -> None:
    signals = {"x": np.array([1.0, -2.0, 3.0])}
    why = sr.explain("eventually(x > 0) and (x < 2)", signals, semantics="cumulative")
    assert why["eventually(x > 0)"].tolist() == [4.0, 3.0, 3.0]
    assert (
        why.robustness.tolist()
        == sr.robustness("eventually(x > 0) and (x < 2)", signals, "cumulative").tolist()
    )
    assert why.binding(()).tolist() == [1, 0, 1]


def test_past_operators_and_paths() -> None:
    signals = {"x": np.array([0.0, 1.0, 2.0]), "y": np.array([1.0, 0.0, 1.0])}
    phi = sr.parse("historically(x < 1.5) or once[0:1](y > 0.5)")
    why = sr.explain(phi, signals)
    assert [str(sub) for _, sub in why.subformulas()] == [
        str(phi),
        "historically(x < 1.5)",
        "x < 1.5",
        "once[0:1](y > 0.5)",
        "y > 0.5",
    ]
    assert why.subformulas()[4][0] == (1, 0)
    assert why[(1, 0)].tolist() == [0.5, -0.5, 0.5]
    assert why["historically( x<1.5 )"].tolist() == [1.5, 0.5, -0.5]  # parsed, not matched
    assert why.binding(()).tolist() == [0, 0, 1]


def test_traces_are_read_only_and_keys_checked() -> None:
    why = sr.explain("(x > 0) and (x > 0)", {"x": np.array([1.0, -1.0])})
    assert list(why.traces()) == ["(x > 0) and (x > 0)", "x > 0"]
    with pytest.raises(ValueError, match="read-only"):
        why["x > 0"][0] = 5.0
    assert {k: v.tolist() for k, v in why.binding_share(()).items()} == {"x > 0": 1.0}
    with pytest.raises(FormulaError, match="not a sub-formula"):
        why["y > 0"]
    with pytest.raises(FormulaError, match="leaves the formula at position 1"):
        why[(0, 0)]
    with pytest.raises(FormulaError, match="not a conjunction or disjunction"):
        why.binding((0,))


def test_a_long_chain_does_not_recurse() -> None:
    x = sr.signal("x")
    phi = x > 0.0
    for k in range(1, 3000):
        phi = phi & (x > float(k))
    why = sr.explain(phi, {"x": np.array([5.0, 10.0])})
    binding = why.binding(())
    assert binding.tolist() == [2999, 2999]
    assert math.isclose(float(why.binding_share(())["x > 2999"]), 1.0)
