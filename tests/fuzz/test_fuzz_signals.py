"""Random signal dicts, signal maps and user algebras: a correct robustness or an STLError."""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import stlreward as sr
from stlreward.shaping import SignalMap
from tests.fuzz.utils import FUZZ, SMALL_FUZZ, outcome, refused

SPEC = "G[0,2](a < 1) & F[0,1](b > 0) | norm(v) <= 2"
T = 6


@st.composite
def arrays(draw: st.DrawFn) -> object:
    """Arrays of every dtype NumPy may be handed, some shapes right, some not, NaN and inf."""
    shape = draw(st.sampled_from([(), (0,), (T,), (T, 1), (T, 2), (2, T), (1, T, 2), (3,)]))
    kind = draw(
        st.sampled_from(
            [
                "float",
                "float32",
                "int",
                "bool",
                "complex",
                "object",
                "str",
                "list",
                "none",
                "scalar",
            ]
        )
    )
    size = int(np.prod(shape))
    values = np.array(
        draw(
            st.lists(
                st.one_of(st.floats(-3, 3), st.sampled_from([np.nan, np.inf, -np.inf, 1e308])),
                min_size=size,
                max_size=size,
            )
        ),
        dtype=np.float64,
    ).reshape(shape)
    with np.errstate(all="ignore"):  # the casts themselves overflow: that is the point
        return _as_kind(draw, values, kind)


def _as_kind(draw: st.DrawFn, values: np.ndarray, kind: str) -> object:
    if kind == "float32":
        return values.astype(np.float32)
    if kind == "int":
        return np.nan_to_num(values).astype(np.int64)
    if kind == "bool":
        return values > 0
    if kind == "complex":
        return values + 1j
    if kind == "object":
        return values.astype(object)
    if kind == "str":
        return values.astype(str)
    if kind == "list":
        return values.tolist()
    if kind == "none":
        return None
    if kind == "scalar":
        return draw(st.sampled_from([1.0, "a", b"x", object()]))
    return values


GOOD = {"a": np.linspace(-1, 2, T), "b": np.cos(np.arange(T)), "v": np.ones((T, 2))}
# Most dicts keep all but one signal valid, so that the one random signal is what is judged.
signal_dicts = st.one_of(
    st.dictionaries(st.sampled_from(["a", "b", "v", "extra"]), arrays(), max_size=4),
    st.builds(
        lambda name, value: {**GOOD, name: value}, st.sampled_from(["a", "b", "v"]), arrays()
    ),
)


@FUZZ
@given(signal_dicts)
def test_random_signal_dicts_evaluate_or_are_refused(signals):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a NumPy warning would mean a silent cast
        rho = outcome(lambda: sr.robustness(SPEC, signals))
    if refused(rho):
        return
    # Accepted: every signal read is real, finite and of a consistent shape, and the result is
    # the robustness of its float64 values.
    clean = {name: np.asarray(signals[name], dtype=np.float64) for name in ("a", "b", "v")}
    assert all(np.isfinite(value).all() for value in clean.values())
    np.testing.assert_array_equal(rho, sr.robustness(SPEC, clean))


sources = st.one_of(
    st.integers(-6, 6),
    st.sampled_from(
        [
            slice(0, 2),
            slice(5, 9),
            [0, 3],
            [7],
            ("pos", 0),
            ("pos", slice(None)),
            ("goal", 4),
            "pos",
            1.5,
            None,
            True,
            (),
            [],
        ]
    ),
    st.sampled_from(
        [
            lambda obs, info: np.zeros(3),
            lambda obs, info: 1 / 0,
            lambda obs, info: obs,
            lambda obs, info: None,
            lambda obs, info: "x",
            lambda obs, info: np.ones((2, 2, 2, 2)),
        ]
    ),
)
observations = st.one_of(
    arrays(),
    st.dictionaries(st.sampled_from(["pos", "goal"]), arrays(), max_size=2),
)


@FUZZ
@given(st.dictionaries(st.sampled_from(["a", "b", "1x", ""]), sources, max_size=3), observations)
def test_random_signal_maps_read_or_are_refused(mapping, obs):
    signal_map = outcome(lambda: SignalMap(mapping))
    if refused(signal_map):
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a NumPy warning would mean a silent cast
        samples = outcome(lambda: signal_map(obs))
    if refused(samples):
        return
    for value in samples.values():
        assert value.dtype == np.float64


def _boom(*args):
    raise RuntimeError("boom")


OPERATORS = {
    "binary": [
        np.maximum,
        lambda a, b: np.maximum(a, b),
        _boom,
        lambda a, b: np.zeros(2),
        lambda a, b: 0.0,
        lambda a, b: None,
        lambda a, b: np.nan_to_num(a + b) * 1j,
        lambda a, b: [a, b],
        lambda a, b: "s",
    ],
    "unary": [
        np.negative,
        lambda v: -v,
        _boom,
        lambda v: v[..., :1],
        lambda v: list(v),
        lambda v: v.astype(str),
    ],
}


@SMALL_FUZZ
@given(
    st.sampled_from(OPERATORS["binary"]),
    st.sampled_from(OPERATORS["binary"]),
    st.sampled_from(OPERATORS["unary"]),
    st.sampled_from(["!(a > 0) | F[0,2](b > 0)", "a > 0 U[0,3] b > 0", "G(a < b)"]),
)
def test_random_algebra_operators_evaluate_or_are_refused(oplus, otimes, negate, spec):
    algebra = sr.Algebra(oplus, otimes, np.inf, -np.inf, negate)
    signals = {"a": np.sin(np.arange(7.0)), "b": np.cos(np.arange(7.0))}
    rho = outcome(lambda: sr.robustness(spec, signals, semantics=algebra))
    if refused(rho):
        return
    assert rho.shape == (7,)
    assert rho.dtype == np.float64
