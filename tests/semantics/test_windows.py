"""The sliding-window kernels against a direct loop over t."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.semantics._windows import shift, sliding_fold, sliding_reduce, window_counts

UFUNCS = [
    (np.maximum, -np.inf),
    (np.minimum, np.inf),
    (np.add, 0.0),
    (np.multiply, 1.0),
    (np.logaddexp, -np.inf),
]


def naive_reduce(
    op: np.ufunc, x: np.ndarray, lo: int, hi: int | None, identity: float
) -> np.ndarray:
    length = x.shape[-1]
    out = np.full(x.shape, identity)
    for t in range(length):
        last = length - 1 if hi is None else min(t + hi, length - 1)
        for tau in range(t + lo, last + 1):
            out[..., t] = op(out[..., t], x[..., tau])
    return out


@settings(max_examples=300, deadline=None)
@given(
    length=st.integers(1, 40),
    lo=st.integers(0, 12),
    width=st.one_of(st.none(), st.integers(1, 45)),
    batch=st.sampled_from([(), (3,), (2, 2)]),
    which=st.integers(0, len(UFUNCS) - 1),
    seed=st.integers(0, 2**16),
)
def test_sliding_reduce_equals_loop(length, lo, width, batch, which, seed) -> None:
    op, identity = UFUNCS[which]
    x = np.random.default_rng(seed).uniform(0.5, 1.5, size=(*batch, length))
    hi = None if width is None else lo + width - 1
    before = x.copy()
    np.testing.assert_allclose(
        sliding_reduce(op, x, lo, hi, identity), naive_reduce(op, x, lo, hi, identity), rtol=1e-12
    )
    np.testing.assert_array_equal(x, before)  # kernels never modify their inputs


def test_sliding_reduce_sums_are_exact_on_block_boundaries() -> None:
    """Van Herk's two halves overlap on a window that is exactly one block; sums must not."""
    x = np.ones(12)
    np.testing.assert_array_equal(sliding_reduce(np.add, x, 0, 3, 0.0), [4] * 9 + [3, 2, 1])


def compose_affine(first: tuple, second: tuple) -> tuple:
    """(a1, b1) ∘ (a2, b2) for maps y ↦ a·y + b: associative, not commutative."""
    return first[0] * second[0], first[0] * second[1] + first[1]


@settings(max_examples=200, deadline=None)
@given(length=st.integers(1, 30), width=st.integers(1, 35), seed=st.integers(0, 2**16))
def test_sliding_fold_equals_ordered_loop(length, width, seed) -> None:
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(-1, 1, size=(2, 2, length))
    out_a, out_b = sliding_fold(compose_affine, (a, b), (1.0, 0.0), width)
    for t in range(length):
        acc = (np.ones(2), np.zeros(2))
        for tau in range(t, min(t + width, length)):
            acc = compose_affine(acc, (a[:, tau], b[:, tau]))
        np.testing.assert_allclose(out_a[:, t], acc[0], rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(out_b[:, t], acc[1], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(
    ("k", "expected"),
    [
        (0, [1, 2, 3]),
        (1, [2, 3, 9]),
        (3, [9, 9, 9]),
        (5, [9, 9, 9]),
        (-1, [9, 1, 2]),
        (-2, [9, 9, 1]),
        (-3, [9, 9, 9]),
    ],
)
def test_shift(k: int, expected: list[float]) -> None:
    np.testing.assert_array_equal(shift(np.array([1.0, 2.0, 3.0]), k, 9.0), expected)


def test_window_counts() -> None:
    np.testing.assert_array_equal(window_counts(5, 1, 2), [2, 2, 2, 1, 0])
    np.testing.assert_array_equal(window_counts(5, 0, None), [5, 4, 3, 2, 1])


@settings(max_examples=40, deadline=None)
@given(
    length=st.integers(1, 600),
    lo=st.integers(0, 12),
    width=st.one_of(st.none(), st.integers(1, 60)),
    semantics=st.sampled_from(["classical", "filtering", "smooth"]),
    seed=st.integers(0, 2**16),
)
def test_past_windows_equal_loop(length, lo, width, semantics, seed) -> None:
    """H and O over [t-hi, t-lo] on traces long enough for van Herk's O(T) path."""
    algebra = sr.semantics.named.resolve_semantics(semantics)
    x = np.random.default_rng(seed).uniform(0, 1, size=length)
    hi = None if width is None else lo + width - 1
    for method, op, identity in (
        (algebra.historically, algebra.otimes, algebra.top),
        (algebra.once, algebra.oplus, algebra.bottom),
    ):
        expected = np.full(length, identity)
        for t in range(length):
            window = x[max(0, t - hi) if hi is not None else 0 : max(t - lo + 1, 0)]
            if semantics == "filtering" and op is algebra.oplus:  # filtering's O is a mean
                expected[t] = window.mean() if window.size else 0.0
                continue
            for value in window:
                expected[t] = op(expected[t], value)
        np.testing.assert_allclose(method(x, lo, hi), expected, rtol=1e-9, atol=1e-12)
