"""The compiled update of one env (monitor/_compiled.py) against the general path it replaces.

One env under classical robustness runs a function generated from the formula; the general
path (a method per node) is kept for everything else and is what the compiled one must equal:
bit for bit, zeros' signs included, through resets, checkpoints and rejected samples.
"""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.errors import MissingSignalError, SignalShapeError, SignalValueError
from tests.monitor.strategies import monitored_formulas
from tests.strategies import SIGNAL_NAMES, traces


def general(spec: sr.Formula | str) -> sr.Monitor:
    """A monitor that keeps the general path (the reference the compiled one must equal)."""
    monitor = sr.Monitor(spec)
    monitor._COMPILE = False  # read when the first sample decides the form
    return monitor


def same(ours: float, theirs: float) -> bool:
    """Equal as bits: the same float, the same sign of zero, or both NaN."""
    if math.isnan(ours) or math.isnan(theirs):
        return math.isnan(ours) and math.isnan(theirs)
    return ours == theirs and math.copysign(1.0, ours) == math.copysign(1.0, theirs)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    phi=monitored_formulas(),
    runs=st.lists(traces(max_length=14), min_size=1, max_size=3),
    as_float=st.booleans(),
)
def test_compiled_equals_the_general_path_bit_for_bit(
    phi: sr.Formula, runs: list[dict[str, np.ndarray]], as_float: bool
) -> None:
    compiled, reference = sr.Monitor(phi), general(phi)
    for episode in runs:
        compiled.reset()
        reference.reset()
        for k in range(len(episode["a"])):
            # Python floats take the fast read, NumPy's float64 the converting one
            sample = {
                name: float(values[k]) if as_float else values[k]
                for name, values in episode.items()
            }
            ours, theirs = compiled.update(sample), reference.update(sample)
            assert type(ours) is float
            assert same(ours, theirs), f"{phi} at update {k + 1}: {ours!r} {theirs!r}"
        assert compiled.steps == reference.steps
    assert compiled._compiled is not None
    assert reference._compiled is None


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(phi=monitored_formulas(), trace=traces(min_length=2, max_length=14), data=st.data())
def test_a_checkpoint_of_the_compiled_update_resumes_with_the_same_values(
    phi: sr.Formula, trace: dict[str, np.ndarray], data: st.DataObject
) -> None:
    length = len(trace["a"])
    cut = data.draw(st.integers(1, length - 1))
    samples = [{name: float(trace[name][k]) for name in SIGNAL_NAMES} for k in range(length)]
    monitor = sr.Monitor(phi)
    for sample in samples[:cut]:
        monitor.update(sample)
    restored = [pickle.loads(pickle.dumps(monitor)), copy.deepcopy(monitor), copy.copy(monitor)]
    rest = [monitor.update(sample) for sample in samples[cut:]]
    for other in restored:
        assert other._compiled is not None
        assert all(
            same(a, b) for a, b in zip(rest, [other.update(s) for s in samples[cut:]], strict=True)
        )


def test_the_method_held_from_before_the_first_sample_runs_the_compiled_update() -> None:
    monitor, reference = sr.Monitor("always[0:2](x < 0.5)"), general("always[0:2](x < 0.5)")
    update = monitor.update  # the method: the generated function is installed by the 1st sample
    values = [update({"x": x}) for x in (0.1, 0.2, 0.3, 0.0, 0.4)]
    assert values[2:] == [reference.update({"x": x}) for x in (0.1, 0.2, 0.3, 0.0, 0.4)][2:]
    assert monitor.steps == 5


SPEC = "historically[0:3]((x < 0.5) and once[1:2](y > 0.1)) or (x > 0) since[0:2] (y > 0.9)"


@pytest.mark.parametrize(
    ("bad", "error", "message"),
    [
        ({"x": math.nan, "y": 0.2}, SignalValueError, r"signal 'x' has nan at step 3"),
        ({"x": 0.2, "y": math.inf}, SignalValueError, r"signal 'y' has inf at step 3"),
        ({"x": 0.2}, MissingSignalError, r"signal 'y'.*step 3"),
        ({"x": object(), "y": 0.1}, SignalValueError, r"signal 'x' is not numeric at step 3"),
        ({"x": [0.2, 0.3], "y": 0.1}, SignalShapeError, r"signal 'x'.*at step 3"),
        ([("x", 0.2)], SignalValueError, r"maps signal names to values"),
    ],
)
def test_a_bad_sample_raises_at_its_update_and_changes_nothing(
    bad: object, error: type[Exception], message: str
) -> None:
    monitor, reference = sr.Monitor(SPEC), general(SPEC)
    rng = np.random.default_rng(5)
    samples = [{"x": float(a), "y": float(b)} for a, b in rng.random((12, 2))]
    for sample in samples[:3]:
        monitor.update(sample)
        reference.update(sample)
    with pytest.raises(error, match=message):
        monitor.update(bad)  # type: ignore[arg-type]
    assert monitor.steps == 3
    for sample in samples[3:]:
        assert same(monitor.update(sample), reference.update(sample))


def test_numbers_of_other_types_are_read_as_floats() -> None:
    monitor, reference = sr.Monitor("x + y < 2"), general("x + y < 2")
    for sample in ({"x": 1, "y": np.float32(0.25)}, {"x": np.float64(0.5), "y": True}):
        ours = monitor.update(sample)  # type: ignore[arg-type]
        assert type(ours) is float
        assert same(ours, reference.update(sample))


def test_an_expression_not_finite_names_it_and_the_step() -> None:
    monitor = sr.Monitor("always[0:1](x / y > 0)")
    monitor.update({"x": 1.0, "y": 2.0})
    with pytest.raises(SignalValueError, match=r"'x / y' is not a finite number at step 1"):
        monitor.update({"x": 1.0, "y": 0.0})
    assert monitor.steps == 1


def test_vector_signals_and_other_semantics_keep_the_general_path() -> None:
    vector = sr.Monitor("norm(pos) < 1 and pos[1] > 0")
    assert vector.update({"pos": np.array([0.1, 0.5])}) == 1 - math.hypot(0.1, 0.5)
    filtering = sr.Monitor("always[0:1](x < 0.5)", "filtering")
    filtering.update({"x": 0.1})
    assert vector._compiled is None
    assert filtering._compiled is None


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_a_batch_whose_sum_overflows_is_still_finite() -> None:
    # the batch checks a sample with one sum; where the sum overflows, the exact check decides
    monitor = sr.Monitor("historically[0:2](x > 0)", num_envs=3)
    out = monitor.update({"x": np.array([1e308, 1e308, 1.0])})
    np.testing.assert_array_equal(out, [1e308, 1e308, 1.0])
    with pytest.raises(SignalValueError, match=r"signal 'x' has inf in env 1 at step 1"):
        monitor.update({"x": np.array([1e308, math.inf, 1.0])})
