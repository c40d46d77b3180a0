"""BHNR with past-time operators inside φ, and the past-window baseline written as a spec.

A BHNR reward at step t of a slice x[i : j] is ρ(φ, x[i : j], t): the future operators of φ see
up to j − 1, and its past operators back to i, never before the slice (docs/shaping.md).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.shaping import PartialSignalRecorder, PastWindowRobustness
from tests.semantics import reference
from tests.strategies import SIGNAL_NAMES, formulas, predicates, traces

REFERENCE = {"classical": reference.CLASSICAL, "filtering": reference.FILTERING}


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    phi=formulas(max_leaves=5),
    episode=traces(min_length=4, max_length=14),
    semantics=st.sampled_from(["classical", "filtering"]),
    data=st.data(),
)
def test_past_operators_see_nothing_before_the_slice(
    phi: sr.Formula, episode: dict, semantics: str, data: st.DataObject
) -> None:
    length = len(episode["a"])
    i = data.draw(st.integers(0, length - 2))
    j = data.draw(st.integers(i + 1, length))
    partial = {name: values[i:j] for name, values in episode.items()}
    rewards = sr.BHNR(sr.G(phi), semantics=semantics).rewards(partial)
    # The definition, run on the slice alone: steps before i do not exist for it.
    expected = reference.evaluate_all(phi, partial, REFERENCE[semantics])
    expected = np.where(np.isfinite(expected), expected, 0.0)  # BHNR's nonfinite_reward
    np.testing.assert_allclose(rewards, expected, rtol=1e-9, atol=1e-12)


def test_a_slice_starts_like_an_episode() -> None:
    """At a slice's first step prev is ⊤, s_prev ⊥, and H/O see that step alone."""
    episode = {"x": np.array([-5.0, 2.0, 3.0, -1.0, 4.0, 1.0])}
    shaper = sr.BHNR("G(historically[0:2](x > 0))", semantics="classical")
    # slices of 3 steps: the second starts at step 3 and does not see x[1], x[2]
    np.testing.assert_array_equal(shaper.rewards({"x": episode["x"][3:]}), [-1.0, -1.0, -1.0])
    np.testing.assert_array_equal(shaper.rewards(episode)[3:], [-1.0, -1.0, -1.0])
    np.testing.assert_array_equal(shaper.rewards(episode)[1:3], [-5.0, -5.0])
    prev = sr.BHNR("G(prev(x > 0) and s_prev(x < 10) or rise(x > 0))", semantics="classical")
    # step 0: prev is +inf, s_prev is -inf, rise(x > 0) = x > 0 and not(-inf) = x
    assert prev.rewards({"x": np.array([4.0, 5.0])})[0] == 4.0


def _recorded(
    shaper: PastWindowRobustness, episode: np.ndarray, signal_map: dict | None = None
) -> np.ndarray:
    """The rewards a recorder hands out, one step of a one-entry observation at a time."""
    recorder = PartialSignalRecorder(shaper, signal_map or {"a": 0}, num_envs=1)
    last = len(episode) - 1
    return np.array(
        [
            recorder.add(np.array([[x]]), [False], [t == last]).rewards[0]
            for t, x in enumerate(episode)
        ]
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    phi=predicates,
    episode=st.lists(st.floats(-3, 3, allow_nan=False), min_size=1, max_size=20),
    window=st.integers(1, 6),
    semantics=st.sampled_from(["classical", "filtering"]),
    outer=st.sampled_from(["G", "F"]),
)
def test_past_window_baseline_is_a_past_spec(
    phi: sr.Formula, episode: list, window: int, semantics: str, outer: str
) -> None:
    """PastWindowRobustness('G φ', w) is `historically[0:w-1] φ` at t for a state formula φ.

    (And 'F φ' is `once[0:w-1] φ`.) Where φ has temporal operators the two differ: the baseline
    cuts φ's look-ahead at t and its look-back at the window's start, the spec at the episode's.
    """
    read = sr.compile_formula(phi).signals
    assume(read)  # a recorder needs a signal to know the trace's length
    spec = sr.G(phi) if outer == "G" else sr.F(phi)
    past = sr.H(phi, (0, window - 1)) if outer == "G" else sr.O(phi, (0, window - 1))
    values = np.array(episode)
    trace = {name: values for name in SIGNAL_NAMES}
    shaper = PastWindowRobustness(spec, window, semantics=semantics, terminal_reward=None)
    # a, b and c are all mapped to the one observation entry
    rewards = _recorded(shaper, values, dict.fromkeys(read, 0))
    np.testing.assert_allclose(rewards, sr.robustness(past, trace, semantics), rtol=1e-12)


@pytest.mark.parametrize(
    ("inner", "values", "t", "baseline", "spec"),
    [
        # the baseline's window [0, 1] at t = 1 cuts F's look-ahead at t: it misses a[2] = 1
        ("F[0:1](a > 0.5)", [1.0, 0.0, 1.0, 1.0], 1, -0.5, 0.5),
        # the baseline's window [1, 2] at t = 2 cuts once's look-back: it misses a[0] = 1
        ("once[0:2](a > 0.5)", [1.0, 0.0, 0.0, 0.0], 2, -0.5, 0.5),
    ],
)
def test_where_the_baseline_and_the_past_spec_differ(
    inner: str, values: list, t: int, baseline: float, spec: float
) -> None:
    shaper = PastWindowRobustness(f"G({inner})", 2, semantics="classical", terminal_reward=None)
    assert _recorded(shaper, np.array(values))[t] == baseline
    past = sr.robustness(f"historically[0:1]({inner})", {"a": np.array(values)})
    assert past[t] == spec
