"""Signals from environments: name each STL signal after a part of the observation.

A :class:`SignalMap` maps signal names to where they live in an observation:

* an index, ``{"x": 0, "theta": 2}``: the signal is ``obs[..., 0]``;
* a slice or a list of indices, ``{"pos": slice(0, 3)}``: a vector signal ``obs[..., 0:3]``;
* a function of the observation and ``info``,
  ``{"err": lambda obs, info: obs[..., 0:3] - obs[..., 12:15]}``;
* for dict observations (Gymnasium ``Dict`` spaces), a ``(key, index)`` pair that reads entry
  ``key`` with an index, slice or index list: ``{"pos": ("observation", slice(0, 3)),
  "goal": ("desired_goal", slice(None))}``. A function then receives the dict of arrays.

Observations carry any leading batch shape (one row per sub-environment), so one call turns a
vector environment's step into one sample per sub-environment.

Which observation is a step's sample is the deliverer's choice; every deliverer in stlreward
passes the *state the action reached* (the next observation, and at an episode's end the real
terminal observation, not the reset one), because the paper's signal is the state trajectory
and a step's reward should judge where its action led.

Example:
    >>> import numpy as np
    >>> from stlreward.shaping import SignalMap
    >>> signal_map = SignalMap({"x": 0, "theta": 2, "pos": slice(0, 2),
    ...                         "speed": lambda obs, info: np.abs(obs[..., 1])})
    >>> obs = np.array([[0.1, -0.5, 0.02, 0.0], [0.3, 0.25, -0.01, 0.0]])  # two sub-envs
    >>> samples = signal_map(obs)
    >>> samples["x"].tolist(), samples["pos"].shape, samples["speed"].tolist()
    ([0.1, 0.3], (2, 2), [0.5, 0.25])
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import MissingSignalError, SignalError, SignalShapeError, SignalValueError
from stlreward.semantics.serial import by_value

__all__ = ["SignalMap", "SignalSource"]

Index = int | slice | Sequence[int]
SignalSource = Index | tuple[str, Index] | Callable[[Any, Any], ArrayLike]
"""Where a signal lives: an observation index, a slice or index list, a ``(key, index)`` pair of
a dict observation, or ``f(obs, info)``."""

Observations = NDArray[Any] | Mapping[str, NDArray[Any]]


class SignalMap:
    """Signal names to observation indices, slices, dict entries or functions of ``(obs, info)``.

    Args:
        sources: name to source. A function receives the observations (shape
            ``(*batch, obs_dim)``, or for dict observations a dict of such arrays) and the
            ``info`` its deliverer was given, and returns an array of shape ``(*batch,)`` or
            ``(*batch, k)``. What ``info`` is depends on the deliverer (docs/shaping.md,
            "What a signal function receives"): ``PartialSignalRecorder.add`` passes one step's
            observations ``(num_envs, obs_dim)`` and the info the loop hands it; batches
            (``add_steps``, and so the SB3 buffers) pass ``(K, num_envs, obs_dim)`` and the list
            of the K steps' infos (for SB3, each a list of per-env dicts).

    Raises:
        SignalError: a name is not an identifier or a source is none of the above.

    Note:
        A signal map pickles its functions by value (:mod:`stlreward.semantics.serial`, with
        ``cloudpickle``, which comes with Stable-Baselines3), so lambdas survive
        ``save_replay_buffer``/``load_replay_buffer``.

    Example:
        >>> import numpy as np
        >>> SignalMap({"x": 0})(np.array([[1.5, 0.0]]))["x"].tolist()
        [1.5]
        >>> obs = {"observation": np.array([[1.0, 2.0, 3.0]]), "desired_goal": np.array([[0.5]])}
        >>> SignalMap({"y": ("observation", 1), "g": ("desired_goal", 0)})(obs)["y"].tolist()
        [2.0]
    """

    def __init__(self, sources: Mapping[str, SignalSource] | SignalMap) -> None:
        if isinstance(sources, SignalMap):
            sources = sources.sources
        if not isinstance(sources, Mapping):
            raise SignalError(
                f"a signal map is a mapping of signal names to observation indices, slices or "
                f"functions, received {type(sources).__name__}"
            )
        self.sources: dict[str, SignalSource] = {}
        for name, source in sources.items():
            if not isinstance(name, str) or not name.isidentifier():
                raise SignalError(f"a signal name must be an identifier, received {name!r}")
            self.sources[name] = _checked_source(name, source)

    @property
    def names(self) -> tuple[str, ...]:
        """The signal names, in the order given."""
        return tuple(self.sources)

    def require(self, names: Iterable[str]) -> None:
        """Check that every name in ``names`` has a source.

        Raises:
            MissingSignalError: naming the first missing signal and the names the map has.
        """
        missing = [name for name in names if name not in self.sources]
        if missing:
            have = ", ".join(repr(name) for name in self.sources) or "none"
            raise MissingSignalError(
                f"the spec reads signal {missing[0]!r}, which the signal map does not provide "
                f"(it maps: {have})"
            )

    def __call__(
        self,
        obs: ArrayLike | Mapping[str, ArrayLike],
        info: Any = None,
        names: Iterable[str] | None = None,
    ) -> dict[str, NDArray[np.float64]]:
        """The signals of a batch of observations.

        Args:
            obs: observations of shape ``(*batch, obs_dim)``, or a dict of such arrays.
            info: passed to function sources.
            names: the signals to compute (default: all).

        Returns:
            Name to float64 array of shape ``(*batch,)`` (vector signals ``(*batch, k)``).

        Raises:
            SignalShapeError: an index is outside the observation, a key is not in a dict
                observation, or a function returns an array whose leading shape is not the
                observations' batch shape.
            SignalValueError: observations or a function's values are not real numbers
                (complex, objects, text).
            SignalError: a function raised (the message names the signal; the exception is
                chained).
        """
        observations, batch = _observations(obs)
        out: dict[str, NDArray[np.float64]] = {}
        for name in self.sources if names is None else names:
            source = self.sources[name]
            if callable(source):
                try:
                    returned = source(observations, info)
                except Exception as error:  # the user's bug, named with its signal
                    raise SignalError(
                        f"signal {name!r}: the function raised {type(error).__name__}: {error}"
                    ) from error
                value = _real(f"signal {name!r}: the function's values", returned)
                if value.shape[: len(batch)] != batch or value.ndim > len(batch) + 1:
                    raise SignalShapeError(
                        f"signal {name!r}: the function returned shape {value.shape} for "
                        f"observations of batch shape {batch}; expected {batch} or "
                        f"{batch + ('k',)}"
                    )
            else:
                value = _read(name, source, observations)
            out[name] = value
        return out

    def __repr__(self) -> str:
        return f"SignalMap({self.sources!r})"

    def __getstate__(self) -> dict[str, Any]:
        sources = {
            name: by_value(source, f"the signal map's function for {name!r}")
            if callable(source)
            else source
            for name, source in self.sources.items()
        }
        return {"sources": sources}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.sources = {name: _thawed(source) for name, source in state["sources"].items()}


def _observations(obs: Any) -> tuple[Observations, tuple[int, ...]]:
    """Float64 observations (a dict stays a dict) and their batch shape (all axes but the last)."""
    if isinstance(obs, Mapping):
        if not obs:
            raise SignalShapeError("the dict observation has no entries")
        entries = {key: _real(f"observation entry {key!r}", value) for key, value in obs.items()}
        batches = {key: value.shape[:-1] for key, value in entries.items() if value.ndim >= 1}
        if len(batches) < len(entries) or len(set(batches.values())) > 1:
            shapes = ", ".join(f"{key!r}: {value.shape}" for key, value in entries.items())
            raise SignalShapeError(
                f"dict observation entries need one batch shape (*batch, d); received {shapes}"
            )
        return entries, next(iter(batches.values()))
    array = _real("the observations", obs)
    if array.ndim < 1:
        raise SignalShapeError(
            f"observations need shape (*batch, obs_dim); received a scalar {array!r}"
        )
    return array, array.shape[:-1]


def _real(what: str, value: Any) -> NDArray[np.float64]:
    """``value`` as float64, refusing complex numbers (NumPy would drop their imaginary part)."""
    if np.iscomplexobj(value):
        raise SignalValueError(f"{what} are complex numbers; signals must be real")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise SignalValueError(f"{what} are not real numbers: {error}") from None


def _read(name: str, source: SignalSource, observations: Observations) -> NDArray[np.float64]:
    if isinstance(observations, Mapping):
        if not isinstance(source, tuple):
            raise SignalShapeError(
                f"signal {name!r} reads observation index {source!r}, but the observations are "
                f"a dict (keys {', '.join(map(repr, observations))}): map it to (key, index)"
            )
        key, index = source
        if key not in observations:
            raise SignalShapeError(
                f"signal {name!r} reads entry {key!r} of a dict observation that has the keys "
                f"{', '.join(map(repr, observations))}"
            )
        array, where = observations[key], f"index {index!r} of entry {key!r}, outside the entry"
    elif isinstance(source, tuple):
        raise SignalShapeError(
            f"signal {name!r} reads dict entry {source[0]!r}, but the observations are an "
            "array: map it to an index"
        )
    else:
        array, index = observations, source
        where = f"observation index {source!r}, outside an observation"
    if isinstance(index, slice) and not _fits(index, array.shape[-1]):
        raise SignalShapeError(
            f"signal {name!r} reads {where} of shape {array.shape[-1:]} (a slice must lie "
            "inside the observation: NumPy would clip it)"
        )
    try:
        return array[..., index]
    except IndexError:
        raise SignalShapeError(
            f"signal {name!r} reads {where} of shape {array.shape[-1:]}"
        ) from None


def _fits(index: slice, size: int) -> bool:
    """Whether ``index`` selects at least one entry and its explicit bounds lie within ``size``
    entries (NumPy clips ``obs[..., 2:6]`` of 4 entries to 2 without a word)."""
    for bound in (index.start, index.stop):
        if bound is not None and not -size <= bound <= size:
            return False
    return len(range(size)[index]) > 0


class _Frozen:
    """A function pickled by value, as files written by earlier versions hold them."""

    def __init__(self, payload: bytes) -> None:
        self.payload = payload


def _thawed(source: Any) -> SignalSource:
    if isinstance(source, _Frozen):
        function: SignalSource = pickle.loads(source.payload)
        return function
    return source  # type: ignore[no-any-return]


def _checked_source(name: str, source: object) -> SignalSource:
    if callable(source):
        return source
    if (
        isinstance(source, tuple)
        and len(source) == 2
        and isinstance(source[0], str)
        and not isinstance(source[1], tuple)
    ):
        return (source[0], _checked_index(name, source[1], source))
    return _checked_index(name, source, source)


def _checked_index(name: str, index: object, source: object) -> Index:
    if isinstance(index, slice):
        return index
    if isinstance(index, int | np.integer) and not isinstance(index, bool):
        return int(index)
    if isinstance(index, Sequence) and not isinstance(index, str | tuple) and index:
        if all(isinstance(i, int | np.integer) and not isinstance(i, bool) for i in index):
            return [int(i) for i in index]
    raise SignalError(
        f"signal {name!r} maps to {source!r} ({type(source).__name__}); expected an observation "
        "index, a slice or a list of indices, a (key, index) pair of a dict observation, or a "
        "function (obs, info) -> array"
    )
