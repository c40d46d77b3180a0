"""Tests of :class:`stlreward.shaping.SignalMap`."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from stlreward.errors import MissingSignalError, SignalError, SignalShapeError, SignalValueError
from stlreward.shaping import SignalMap

OBS = np.arange(12.0).reshape(2, 6)  # two sub-envs, six observation entries


def test_indices_slices_lists_and_functions_read_the_observation():
    signal_map = SignalMap(
        {
            "x": 0,
            "pos": slice(0, 3),
            "picked": [5, 1],
            "err": lambda obs, info: obs[..., 0:3] - obs[..., 3:6] * info["k"],
        }
    )
    samples = signal_map(OBS, {"k": 2.0})
    assert samples["x"].tolist() == [0.0, 6.0]
    assert samples["pos"].tolist() == [[0, 1, 2], [6, 7, 8]]
    assert samples["picked"].tolist() == [[5, 1], [11, 7]]
    np.testing.assert_array_equal(samples["err"], OBS[:, 0:3] - 2 * OBS[:, 3:6])
    assert all(value.dtype == np.float64 for value in samples.values())
    assert list(signal_map(OBS, {"k": 1}, names=["x"])) == ["x"]


def test_any_leading_batch_shape_is_kept():
    samples = SignalMap({"x": 1, "v": slice(2, 4)})(np.zeros((5, 3, 6)))
    assert samples["x"].shape == (5, 3)
    assert samples["v"].shape == (5, 3, 2)


def test_bad_sources_are_refused_with_the_value():
    with pytest.raises(SignalError, match=r"signal 'x' maps to 'a' \(str\); expected an obs"):
        SignalMap({"x": "a"})
    with pytest.raises(SignalError, match=r"maps to True \(bool\)"):
        SignalMap({"x": True})
    with pytest.raises(SignalError, match="must be an identifier, received '1x'"):
        SignalMap({"1x": 0})
    with pytest.raises(SignalError, match="received list"):
        SignalMap([("x", 0)])  # type: ignore[arg-type]


def test_bad_reads_name_the_signal_and_the_shapes():
    with pytest.raises(SignalShapeError, match=r"'x' reads observation index 9, outside .*\(6,\)"):
        SignalMap({"x": 9})(OBS)
    with pytest.raises(SignalShapeError, match=r"signal 'f': the function returned shape \(3,\)"):
        SignalMap({"f": lambda obs, info: np.zeros(3)})(OBS)


def test_require_names_the_missing_signal():
    with pytest.raises(MissingSignalError, match=r"reads signal 'theta', .*it maps: 'x'"):
        SignalMap({"x": 0}).require(["x", "theta"])


def test_dict_observations_are_read_by_key_and_index():
    obs = {"observation": np.arange(6.0).reshape(2, 3), "goal": np.array([[9.0], [8.0]])}
    signal_map = SignalMap(
        {
            "y": ("observation", 1),
            "pos": ("observation", slice(0, 2)),
            "g": ("goal", slice(None)),
            "d": lambda o, info: o["observation"][..., 0] - o["goal"][..., 0],
        }
    )
    samples = signal_map(obs)
    assert samples["y"].tolist() == [1.0, 4.0]
    assert samples["pos"].tolist() == [[0, 1], [3, 4]]
    assert samples["g"].tolist() == [[9.0], [8.0]]
    assert samples["d"].tolist() == [-9.0, -5.0]
    with pytest.raises(SignalShapeError, match=r"entry 'pos' of a dict observation that has the"):
        SignalMap({"x": ("pos", 0)})(obs)
    with pytest.raises(SignalShapeError, match=r"index 5 of entry 'goal', outside the entry"):
        SignalMap({"x": ("goal", 5)})(obs)
    with pytest.raises(SignalShapeError, match="reads dict entry 'goal', but the observations are"):
        SignalMap({"x": ("goal", 0)})(OBS)
    with pytest.raises(SignalError, match=r"maps to \('goal', 'a'\)"):
        SignalMap({"x": ("goal", "a")})


def test_complex_or_non_numeric_values_are_refused():
    with pytest.raises(SignalValueError, match="the observations are complex"):
        SignalMap({"x": 0})(OBS + 1j)
    with pytest.raises(SignalValueError, match="signal 'f': the function's values are complex"):
        SignalMap({"f": lambda obs, info: obs[..., 0] * 1j})(OBS)
    with pytest.raises(SignalValueError, match="the observations are not real numbers"):
        SignalMap({"x": 0})(np.array([["a", "b"]], dtype=object))


def test_functions_pickle_by_value():
    offset = 2.0
    restored = pickle.loads(
        pickle.dumps(SignalMap({"x": lambda obs, info: obs[..., 0] + offset, "y": 1}))
    )
    assert restored(OBS)["x"].tolist() == [2.0, 8.0]
    assert restored.sources["y"] == 1


def test_a_function_that_raises_is_named():
    with pytest.raises(SignalError, match="signal 'f': the function raised ZeroDivisionError"):
        SignalMap({"f": lambda obs, info: 1 / 0})(OBS)
