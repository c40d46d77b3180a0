"""Signals from environments: name each STL signal after a part of the observation.

A :class:`SignalMap` maps signal names to where they live in an observation:

* an index, ``{"x": 0, "theta": 2}``: the signal is ``obs[..., 0]``;
* a slice or a list of indices, ``{"pos": slice(0, 3)}``: a vector signal ``obs[..., 0:3]``;
* a function of the observation and ``info``,
  ``{"err": lambda obs, info: obs[..., 0:3] - obs[..., 12:15]}``.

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

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import MissingSignalError, SignalError, SignalShapeError

__all__ = ["SignalMap", "SignalSource"]

SignalSource = int | slice | Sequence[int] | Callable[[NDArray[Any], Any], ArrayLike]
"""Where a signal lives: an observation index, a slice or index list, or ``f(obs, info)``."""


class SignalMap:
    """Signal names to observation indices, slices or functions of ``(obs, info)``.

    Args:
        sources: name to source. A function receives the observations (shape
            ``(*batch, obs_dim)``) and the ``info`` its deliverer was given, and returns an
            array of shape ``(*batch,)`` or ``(*batch, k)``. ``PartialSignalRecorder.add``
            passes one step's observations ``(num_envs, obs_dim)`` and the info the loop
            hands it; batches (``add_steps``, and so the SB3 buffers) pass ``(K, num_envs,
            obs_dim)`` and the list of the K steps' infos (for SB3, lists of per-env dicts).

    Raises:
        SignalError: a name is not an identifier or a source is none of the above.

    Example:
        >>> import numpy as np
        >>> SignalMap({"x": 0})(np.array([[1.5, 0.0]]))["x"].tolist()
        [1.5]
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
        self, obs: ArrayLike, info: Any = None, names: Iterable[str] | None = None
    ) -> dict[str, NDArray[np.float64]]:
        """The signals of a batch of observations.

        Args:
            obs: observations of shape ``(*batch, obs_dim)``.
            info: passed to function sources.
            names: the signals to compute (default: all).

        Returns:
            Name to float64 array of shape ``(*batch,)`` (vector signals ``(*batch, k)``).

        Raises:
            SignalShapeError: an index is outside the observation, or a function returns an
                array whose leading shape is not the observations' batch shape.
        """
        observations = np.asarray(obs)
        if observations.ndim < 1:
            raise SignalShapeError(
                f"observations need shape (*batch, obs_dim); received a scalar {observations!r}"
            )
        batch = observations.shape[:-1]
        # One conversion, then each index or slice source is a view of it.
        as_float = np.asarray(observations, dtype=np.float64)
        out: dict[str, NDArray[np.float64]] = {}
        for name in self.sources if names is None else names:
            source = self.sources[name]
            if callable(source):
                value = np.asarray(source(observations, info), dtype=np.float64)
                if value.shape[: len(batch)] != batch or value.ndim > len(batch) + 1:
                    raise SignalShapeError(
                        f"signal {name!r}: the function returned shape {value.shape} for "
                        f"observations of shape {observations.shape}; expected {batch} or "
                        f"{batch + ('k',)}"
                    )
            else:
                try:
                    value = as_float[..., source]
                except IndexError:
                    raise SignalShapeError(
                        f"signal {name!r} reads observation index {source!r}, outside "
                        f"observations of shape {observations.shape}"
                    ) from None
            out[name] = value
        return out

    def __repr__(self) -> str:
        return f"SignalMap({self.sources!r})"


def _checked_source(name: str, source: object) -> SignalSource:
    if callable(source) or isinstance(source, slice):
        return source
    if isinstance(source, bool):
        raise SignalError(_bad_source(name, source))
    if isinstance(source, int | np.integer):
        return int(source)
    if isinstance(source, Sequence) and not isinstance(source, str) and source:
        if all(isinstance(i, int | np.integer) and not isinstance(i, bool) for i in source):
            return [int(i) for i in source]
    raise SignalError(_bad_source(name, source))


def _bad_source(name: str, source: object) -> str:
    return (
        f"signal {name!r} maps to {source!r} ({type(source).__name__}); expected an observation "
        "index, a slice or a list of indices, or a function (obs, info) -> array"
    )
