"""The monitor equals rtamt 0.4.10's online monitor, update for update, where both give a value.

rtamt monitors a bounded-future formula by *pastifying* it: its update at step n gives the value
of step n − horizon. Before the first such step exists it returns values of windows clipped at
the trace's start, which belong to no step (the monitor returns NaN there), and a ``prev``,
``rise`` or ``fall`` over a pastified future operator reads those values as if they were steps:
there rtamt's online values differ from its own offline ones. The oracle therefore covers the
formulas whose online and offline meanings agree in rtamt: past-time formulas (horizon 0) and
formulas of the future fragment. Within those, rtamt's online ``since`` with a window starting
at lo > 0 gives values at steps t < lo where no step of the window exists (its offline monitor,
and the monitor here, give ⊥): updates where rtamt's online value differs from its own offline
value of that step are its warm-up artefacts and are not compared; so are those where its
pastification shifts the operands of a connective whose horizons differ by different amounts
(``eventually[0:15](x > 0.95) and always[3:9](y > 0.02)`` pairs the always of one step with
the eventually of another, unlike its offline monitor).
"""

from __future__ import annotations

import logging
import math
import traceback

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

import stlreward as sr
from stlreward.logic.traversal import horizon, looks_back
from tests.monitor.strategies import monitored_formulas, monitored_future_formulas
from tests.strategies import traces

rtamt = pytest.importorskip("rtamt")
logging.getLogger().setLevel(logging.ERROR)  # rtamt logs a warning per undeclared variable


def rtamt_online(spec_text: str, trace: dict[str, np.ndarray]) -> list[float]:
    """rtamt's online value at each update of ``trace``."""
    spec = rtamt.StlDiscreteTimeOnlineSpecification()
    for name in trace:
        spec.declare_var(name, "float")
    spec.spec = spec_text
    try:
        spec.parse()
    except rtamt.RTAMTException:
        assume(False)  # text rtamt's parser does not accept (e.g. "a < a - 0")
    spec.pastify()
    length = len(next(iter(trace.values())))
    out = []
    for k in range(length):
        try:
            out.append(spec.update(k, [(name, float(v[k])) for name, v in trace.items()]))
        except IndexError as error:
            # the crash the offline oracle discards (rtamt 0.4.10's visitUntil); others are news
            if traceback.extract_tb(error.__traceback__)[-1].name != "visitUntil":
                raise
            assume(False)
    return out


def rtamt_offline(spec_text: str, trace: dict[str, np.ndarray]) -> np.ndarray:
    spec = rtamt.StlDiscreteTimeOfflineSpecification()
    for name in trace:
        spec.declare_var(name, "float")
    spec.spec = spec_text
    spec.parse()
    length = len(next(iter(trace.values())))
    dataset = {"time": list(range(length))}
    dataset.update({name: list(map(float, values)) for name, values in trace.items()})
    try:
        return np.array([value for _, value in spec.evaluate(dataset)], dtype=float)
    except IndexError as error:
        if traceback.extract_tb(error.__traceback__)[-1].name != "visitUntil":
            raise
        assume(False)
        raise


def ours(spec: sr.Formula | str, trace: dict[str, np.ndarray]) -> list[float]:
    monitor = sr.Monitor(spec)
    length = len(next(iter(trace.values())))
    return [monitor.update({name: v[k] for name, v in trace.items()}) for k in range(length)]


def assert_same_where_ours_exists(spec: sr.Formula | str, trace: dict) -> int:
    """Compare update by update; return how many updates were compared."""
    mine, theirs = ours(spec, trace), rtamt_online(str(spec), trace)
    offline = rtamt_offline(str(spec), trace)
    delay = sr.Monitor(spec).delay
    compared = 0
    for k, (a, b) in enumerate(zip(mine, theirs, strict=True)):
        if math.isnan(a) or not (b == offline[k - delay] or math.isnan(b)):
            continue
        # rtamt's iff/xor of two equal infinities is inf - inf = NaN (stlreward: 0), as offline
        if math.isnan(b):
            continue
        assert a == b, f"{spec} at update {k}: ours {a}, rtamt {b}"
        compared += 1
    return compared


SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(phi=monitored_formulas(), trace=traces(min_length=2))
def test_past_time_formulas_equal_rtamt(phi: sr.Formula, trace: dict) -> None:
    assume(horizon(phi, 1.0) == 0)
    assert_same_where_ours_exists(phi, trace)


@SETTINGS
@given(phi=monitored_future_formulas(), trace=traces(min_length=2))
def test_future_formulas_equal_rtamt(phi: sr.Formula, trace: dict) -> None:
    assert not looks_back(phi)
    assert_same_where_ours_exists(phi, trace)


@pytest.mark.parametrize(
    "spec",
    [
        "historically[0:10]((x < 0.5) and once[0:5](y > 0.1))",
        "always[0:10](x < 0.5)",
        "historically[0:100](x < 0.9)",
        "(x < 0.9) since[0:30] (y > 0.5)",
        "(x < 0.9) until[2:20] (y > 0.7)",
        "eventually[0:15](x > 0.95) and always[3:15](y > 0.02)",
    ],
)
def test_the_benchmark_specs_equal_rtamt_on_a_long_trace(spec: str) -> None:
    rng = np.random.default_rng(11)
    trace = {"x": rng.random(300), "y": rng.random(300)}
    assert assert_same_where_ours_exists(spec, trace) >= 265
