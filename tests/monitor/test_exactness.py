"""The monitor's values equal the offline engine's, on every prefix, through resets.

After the n-th update of an episode the monitor gives the value of step ``n - 1 - delay``;
the offline :func:`stlreward.robustness` of the episode's first n samples gives the same value
at that step (bit for bit under classical robustness, whose windows take min and max; to
rounding where a semantics sums over a window).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import stlreward as sr
from tests.monitor.strategies import monitored_formulas
from tests.strategies import SIGNAL_NAMES, traces


def budget(examples: int) -> settings:
    return settings(
        max_examples=examples, deadline=None, suppress_health_check=[HealthCheck.too_slow]
    )


LUKASIEWICZ = sr.Algebra(
    oplus=lambda a, b: np.minimum(1.0, a + b),
    otimes=lambda a, b: np.maximum(0.0, a + b - 1.0),
    top=1.0,
    bottom=0.0,
    negate=lambda v: 1.0 - v,
    predicate=lambda margin, strict: np.clip(0.5 + margin, 0.0, 1.0),
    name="lukasiewicz",
)
"""A user's algebra: not distributive, so its until runs on the window (the offline way)."""


def expected(phi: sr.Formula, semantics: object, episode: dict, n: int, delay: int) -> float:
    """The offline value of step n - 1 - delay on the episode's first n samples (NaN if none)."""
    step = n - 1 - delay
    if step < 0:
        return math.nan
    prefix = {name: values[:n] for name, values in episode.items()}
    return float(sr.robustness(phi, prefix, semantics)[step])  # type: ignore[arg-type]


def assert_equal(ours: float, theirs: float, exact: bool, where: str) -> None:
    if exact or math.isnan(theirs) or math.isinf(theirs):
        assert ours == theirs or (math.isnan(ours) and math.isnan(theirs)), where
    else:
        assert math.isclose(ours, theirs, rel_tol=1e-9, abs_tol=1e-12), where


@st.composite
def episodes(draw: st.DrawFn) -> list[dict[str, np.ndarray]]:
    """One to three traces, fed one after the other with a reset between them."""
    return draw(st.lists(traces(max_length=12), min_size=1, max_size=3))


@budget(150)
@given(phi=monitored_formulas(), runs=episodes())
def test_one_env_equals_offline_on_every_prefix(phi: sr.Formula, runs: list[dict]) -> None:
    monitor = sr.Monitor(phi)
    for episode in runs:
        monitor.reset()
        for n in range(1, len(episode["a"]) + 1):
            ours = monitor.update({name: values[n - 1] for name, values in episode.items()})
            assert isinstance(ours, float)
            theirs = expected(phi, "classical", episode, n, monitor.delay)
            assert_equal(ours, theirs, exact=True, where=f"{phi} at update {n}: {ours} {theirs}")


@st.composite
def batch_runs(draw: st.DrawFn) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Samples of 3 envs over up to 16 updates, and for each update the envs reset before it."""
    length = draw(st.integers(1, 16))
    values = draw(traces(min_length=3 * length, max_length=3 * length))
    samples = {name: values[name].reshape(length, 3) for name in SIGNAL_NAMES}
    resets = np.array(draw(st.lists(st.booleans(), min_size=3 * length, max_size=3 * length)))
    resets = resets.reshape(length, 3) & (np.random.default_rng(0).random((length, 3)) < 0.3)
    return resets, samples


def check_batch(phi: sr.Formula, semantics: object, run: tuple, exact: bool) -> None:
    resets, samples = run
    length = resets.shape[0]
    monitor = sr.Monitor(phi, semantics, num_envs=3)  # type: ignore[arg-type]
    starts = np.zeros(3, dtype=int)  # first update of each env's current episode
    for k in range(length):
        if resets[k].any():
            monitor.reset(resets[k])
            starts[resets[k]] = k
        out = monitor.update({name: samples[name][k] for name in SIGNAL_NAMES})
        assert out.shape == (3,)
        for env in range(3):
            episode = {name: samples[name][starts[env] : k + 1, env] for name in SIGNAL_NAMES}
            n = k + 1 - starts[env]
            theirs = expected(phi, semantics, episode, n, monitor.delay)
            where = f"{phi} ({semantics}), env {env}, update {k}: {out[env]} {theirs}"
            assert_equal(float(out[env]), theirs, exact, where)


@budget(80)
@given(phi=monitored_formulas(), run=batch_runs())
def test_batch_with_resets_of_some_envs_equals_offline(phi: sr.Formula, run: tuple) -> None:
    check_batch(phi, "classical", run, exact=True)


@budget(50)
@given(phi=monitored_formulas("filtering"), run=batch_runs())
def test_filtering(phi: sr.Formula, run: tuple) -> None:
    check_batch(phi, "filtering", run, exact=False)


@budget(50)
@given(phi=monitored_formulas("smooth"), run=batch_runs())
def test_smooth(phi: sr.Formula, run: tuple) -> None:
    check_batch(phi, sr.Smooth(temperature=0.5), run, exact=False)


@budget(50)
@given(phi=monitored_formulas("agm"), run=batch_runs())
def test_agm(phi: sr.Formula, run: tuple) -> None:
    check_batch(phi, "agm", run, exact=False)


@budget(50)
@given(phi=monitored_formulas("cumulative"), run=batch_runs())
def test_cumulative(phi: sr.Formula, run: tuple) -> None:
    check_batch(phi, "cumulative", run, exact=False)


@budget(40)
@given(phi=monitored_formulas("smooth"), run=batch_runs())  # no since: as smooth, no semiring
def test_user_algebra(phi: sr.Formula, run: tuple) -> None:
    check_batch(phi, LUKASIEWICZ, run, exact=False)


@budget(40)
@given(phi=monitored_formulas(), runs=episodes())
def test_one_env_of_filtering_returns_floats_equal_to_offline(
    phi: sr.Formula, runs: list[dict]
) -> None:
    monitor = sr.Monitor(phi, "filtering")
    for episode in runs:
        monitor.reset()
        for n in range(1, len(episode["a"]) + 1):
            ours = monitor.update({name: values[n - 1] for name, values in episode.items()})
            assert isinstance(ours, float)
            theirs = expected(phi, "filtering", episode, n, monitor.delay)
            assert_equal(ours, theirs, exact=False, where=f"{phi} at update {n}")


def test_wide_windows_on_a_long_trace() -> None:
    rng = np.random.default_rng(3)
    trace = {"x": rng.random(1500), "y": rng.random(1500)}
    specs = [
        "historically[0:1000](x < 0.9)",
        "always[0:1000](x < 0.999)",
        "(x < 0.95) since[0:100] (y > 0.1)",
        "(x < 0.95) until[3:100] (y > 0.9)",
        "once[5:400](y > 0.99) and eventually[0:200](x > 0.5)",
    ]
    for spec in specs:
        monitor = sr.Monitor(spec)
        ours = [
            monitor.update({"x": x, "y": y}) for x, y in zip(trace["x"], trace["y"], strict=True)
        ]
        offline = sr.robustness(spec, trace)
        np.testing.assert_array_equal(ours[monitor.delay :], offline[: 1500 - monitor.delay])
        assert all(math.isnan(v) for v in ours[: monitor.delay])
