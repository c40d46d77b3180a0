"""The monitor's contract besides its values: delay, refusals, errors, resets, checkpoints."""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.errors import (
    FormulaError,
    MissingSignalError,
    SemanticsError,
    SignalShapeError,
    SignalValueError,
    UsageError,
)
from tests.monitor.strategies import monitored_formulas
from tests.strategies import traces


@pytest.mark.parametrize(
    ("spec", "delay"),
    [
        ("historically[0:10](x < 0.5)", 0),
        ("always[0:10](x < 0.5)", 10),
        ("historically[0:10]((x < 0.5) and once[0:5](y > 0.1))", 0),
        ("(x < 0.5) since[0:100] (y > 0.1)", 0),
        ("eventually[2:4](x > 0) and next(y > 0)", 4),
        ("once[3:5](eventually[0:2](x > 0))", 0),
        ("once[1:5](eventually[0:4](x > 0))", 3),
        ("(x > 0) until[1:3] prev(y > 0)", 3),
    ],
)
def test_delay_is_the_future_horizon(spec: str, delay: int) -> None:
    assert sr.Monitor(spec).delay == delay


def test_dt_turns_intervals_into_steps() -> None:
    assert sr.Monitor("always[0:0.5](x > 0)", dt=0.1).delay == 5


@pytest.mark.parametrize(
    "spec", ["always(x > 0)", "eventually[2:inf](x > 0)", "historically(x U y > 0)"]
)
def test_unbounded_future_is_refused(spec: str) -> None:
    with pytest.raises(FormulaError, match="to the end of the trace"):
        sr.Monitor(spec)


def test_unbounded_past_is_monitored() -> None:
    monitor = sr.Monitor("historically(x > 0) and (y > 0) since (x > 1)")
    values = [monitor.update({"x": x, "y": 1.0}) for x in (2.0, 0.5, 3.0)]
    assert values == [1.0, 0.5, 0.5]


def test_semantics_without_a_streaming_since_is_refused_by_name() -> None:
    with pytest.raises(SemanticsError, match="since under the semantics 'smooth"):
        sr.Monitor("(x > 0) since[0:3] (y > 0)", sr.Smooth(0.5))


def test_algebra_overriding_a_window_operator_is_refused() -> None:
    class Odd(sr.Algebra):
        def always(self, value: np.ndarray, lo: int, hi: int | None) -> np.ndarray:
            return value

    algebra = Odd(np.maximum, np.minimum, math.inf, -math.inf, np.negative, name="odd")
    with pytest.raises(SemanticsError, match="overrides always"):
        sr.Monitor("always[0:2](x > 0)", algebra)
    assert sr.Monitor("eventually[0:2](x > 0)", algebra).update({"x": 1.0}) != 0


def test_bad_text_raises_the_parser_error() -> None:
    with pytest.raises(sr.errors.STLSyntaxError):
        sr.Monitor("always[0:2](x <")


def test_a_nan_names_signal_and_step_and_changes_nothing() -> None:
    monitor = sr.Monitor("historically[0:3](x < 0.5) and once[0:2](y > 0)")
    reference = sr.Monitor("historically[0:3](x < 0.5) and once[0:2](y > 0)")
    for x in (0.1, 0.2, 0.3):
        assert monitor.update({"x": x, "y": x}) == reference.update({"x": x, "y": x})
    with pytest.raises(SignalValueError, match=r"signal 'y' has nan at step 3"):
        monitor.update({"x": 0.0, "y": math.nan})
    assert monitor.steps == 3
    assert monitor.update({"x": 0.4, "y": -1.0}) == reference.update({"x": 0.4, "y": -1.0})


def test_a_missing_signal_is_named() -> None:
    monitor = sr.Monitor("(x < 0.5) and (y > 0)")
    with pytest.raises(MissingSignalError, match="signal 'y'.*step 0.*given: 'x'"):
        monitor.update({"x": 0.0})


def test_division_by_zero_names_the_expression_and_step() -> None:
    monitor = sr.Monitor("x / y > 1")
    assert monitor.update({"x": 3.0, "y": 1.0}) == 2.0
    with pytest.raises(SignalValueError, match=r"'x / y' is not a finite number at step 1"):
        monitor.update({"x": 3.0, "y": 0.0})


def test_batch_errors_name_the_env() -> None:
    monitor = sr.Monitor("always[0:2](x < 0.5)", num_envs=3)
    monitor.update({"x": np.zeros(3)})
    with pytest.raises(SignalValueError, match=r"signal 'x' has inf in env 2 at step 1"):
        monitor.update({"x": np.array([0.0, 0.0, math.inf])})
    with pytest.raises(SignalShapeError, match=r"needs shape \(3,\); received shape \(2,\)"):
        monitor.update({"x": np.zeros(2)})
    with pytest.raises(UsageError, match="booleans of shape"):
        monitor.reset(np.array([1, 0, 1]))


def test_vector_signals_one_env_and_batch() -> None:
    spec = "historically[0:2](norm(pos - goal) < 1) and pos[2] > 0"
    one = sr.Monitor(spec)
    batch = sr.Monitor(spec, num_envs=2)
    trace = np.array([[0.1, 0.2, 0.3], [0.5, 0.5, -0.1], [0.0, 0.0, 0.2]])
    goal = np.zeros(3)
    offline = sr.robustness(spec, {"pos": trace, "goal": np.zeros((3, 3))})
    for k in range(3):
        assert one.update({"pos": trace[k], "goal": goal}) == offline[k]
        out = batch.update({"pos": np.stack([trace[k], trace[k]]), "goal": np.zeros((2, 3))})
        np.testing.assert_array_equal(out, [offline[k], offline[k]])


def test_first_sample_decides_one_env_or_a_batch() -> None:
    monitor = sr.Monitor("x > 0")
    assert isinstance(monitor.update({"x": 1}), float)
    assert monitor.num_envs is None
    batch = sr.Monitor("x > 0")
    np.testing.assert_array_equal(batch.update({"x": np.array([1.0, -1.0])}), [1.0, -1.0])
    assert batch.num_envs == 2
    with pytest.raises(SignalShapeError, match="one env is a number"):
        monitor.update({"x": np.array([1.0, 2.0])})


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    phi=monitored_formulas(),
    trace=traces(min_length=2),
    cut=st.integers(0, 14),
    batch=st.booleans(),
    semantics=st.sampled_from(["classical", "filtering"]),
)
def test_a_checkpoint_resumes_with_the_same_values(
    phi: sr.Formula, trace: dict, cut: int, batch: bool, semantics: str
) -> None:
    def sample(k: int) -> dict:
        if batch:
            return {name: np.array([v[k], -v[k]]) for name, v in trace.items()}
        return {name: v[k] for name, v in trace.items()}

    length = len(trace["a"])
    cut = min(cut, length)
    monitor = sr.Monitor(phi, semantics, num_envs=2 if batch else None)
    for k in range(cut):
        monitor.update(sample(k))
    copies = [pickle.loads(pickle.dumps(monitor)), copy.copy(monitor), copy.deepcopy(monitor)]
    resumed = [[np.asarray(c.update(sample(k))) for k in range(cut, length)] for c in copies]
    original = [np.asarray(monitor.update(sample(k))) for k in range(cut, length)]
    for values in resumed:
        for ours, theirs in zip(values, original, strict=True):
            np.testing.assert_array_equal(ours, theirs)


def test_resetting_one_env_leaves_the_others() -> None:
    monitor = sr.Monitor("historically[0:5](x > 0)", num_envs=2)
    monitor.update({"x": np.array([-1.0, -2.0])})
    monitor.reset(np.array([True, False]))
    out = monitor.update({"x": np.array([3.0, 3.0])})
    np.testing.assert_array_equal(out, [3.0, -2.0])
    np.testing.assert_array_equal(monitor.steps, [1, 2])


def test_one_env_refuses_a_partial_mask() -> None:
    monitor = sr.Monitor("x > 0")
    monitor.update({"x": 1.0})
    with pytest.raises(UsageError, match="resets as a whole"):
        monitor.reset(np.array([False]))
    monitor.reset(np.array([True]))
    assert monitor.steps == 0
