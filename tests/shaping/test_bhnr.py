"""Tests of :class:`stlreward.shaping.BHNR`: the sliding variant, its options, pickling."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import stlreward as sr
from stlreward.errors import MissingSignalError, SemanticsError, ShapingError


@pytest.mark.parametrize("semantics", ["classical", "filtering"])
@pytest.mark.parametrize("length", [1, 3, 7, 40])
def test_sliding_rewards_equal_one_window_per_step(semantics, length):
    shaper = sr.BHNR("G(F[0,2](x > 0) & norm(v) < 1)", semantics)
    rng = np.random.default_rng(length)
    signal = {"x": rng.normal(size=(2, 25)), "v": rng.normal(scale=0.6, size=(2, 25, 3))}
    expected = [
        [
            shaper.rewards({name: s[b, t : t + length] for name, s in signal.items()})[0]
            for t in range(25)
        ]
        for b in range(2)
    ]
    np.testing.assert_allclose(shaper.sliding_rewards(signal, length), expected, rtol=1e-12)


def test_sliding_rewards_errors_name_the_problem():
    shaper = sr.BHNR("G(x > 0)")
    with pytest.raises(ShapingError, match="length must be a positive integer, received 0"):
        shaper.sliding_rewards({"x": np.zeros(3)}, 0)
    with pytest.raises(MissingSignalError, match="signal 'x', which was not given"):
        shaper.sliding_rewards({"y": np.zeros(3)}, 2)


def test_terminal_reward_worst_is_bottom_of_filtering_and_refused_under_classical():
    assert sr.BHNR("G(x > 0)").resolve_terminal_reward() == 0.0
    assert sr.BHNR("G(x > 0)", "classical", terminal_reward=-20).resolve_terminal_reward() == -20.0
    assert sr.BHNR("G(x > 0)", "classical", terminal_reward=None).resolve_terminal_reward() is None
    with pytest.raises(SemanticsError, match=r"terminal_reward='worst' needs rewards bounded"):
        sr.BHNR("G(x > 0)", "smooth").resolve_terminal_reward()
    with pytest.raises(ShapingError, match="'worst', a finite number or None, received 'best'"):
        sr.BHNR("G(x > 0)", terminal_reward="best")  # type: ignore[arg-type]
    with pytest.raises(ShapingError, match="received nan"):
        sr.BHNR("G(x > 0)", terminal_reward=float("nan"))


def test_a_shaper_pickles_and_rewards_the_same_after():
    shaper = sr.BHNR(
        "G(F[0,1](x > 0))", "classical", dt=0.5, terminal_reward=-1.0, scales={"x": 2.0}
    )
    loaded = pickle.loads(pickle.dumps(shaper))
    signal = {"x": np.array([0.5, -1.0, 2.0, -3.0])}
    np.testing.assert_array_equal(loaded.rewards(signal), shaper.rewards(signal))
    assert (loaded.spec, loaded.terminal_reward, loaded.plan.dt) == (shaper.spec, -1.0, 0.5)
