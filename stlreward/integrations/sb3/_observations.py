"""SB3's observations one step or a stack of steps at a time, as arrays or as dicts of arrays
(``Dict`` spaces): the copies, stacks and comparisons the STL buffers need of both kinds, and
which kind a buffer being built stores."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "copied",
    "differs",
    "space_argument",
    "per_env",
    "preceding",
    "stacked",
    "steps_of",
]


def copied(obs: Any) -> Any:
    """A copy of one step's observations (a dict: of each entry)."""
    if isinstance(obs, dict):
        return {key: np.array(value) for key, value in obs.items()}
    return np.array(obs)


def per_env(obs: Any, shape: Any) -> Any:
    """A copy of one step's observations in SB3's stored shape ``(n_envs, *obs_shape)``."""
    if isinstance(shape, dict):
        return {key: per_env(obs[key], entry) for key, entry in shape.items()}
    array = np.array(obs)
    return array.reshape(-1, *shape)


def stacked(items: list[Any]) -> Any:
    """Steps' observations stacked on a new first axis (dicts: entry by entry)."""
    if isinstance(items[0], dict):
        return {key: np.stack([item[key] for item in items]) for key in items[0]}
    return np.stack(items)


def steps_of(obs: Any, start: int, stop: int | None = None) -> Any:
    """Steps ``start:stop`` of a stack of observations (a dict: of each entry); with no
    ``stop``, step ``start`` alone."""
    where = start if stop is None else slice(start, stop)
    if isinstance(obs, dict):
        return {key: value[where] for key, value in obs.items()}
    return obs[where]


def preceding(next_obs: Any, last: Any) -> Any:
    """For each step of a stack, the next observation of the step before it."""
    if isinstance(next_obs, dict):
        lasts = dict.fromkeys(next_obs) if last is None else last
        return {key: preceding(value, lasts[key]) for key, value in next_obs.items()}
    first = next_obs[:1] if last is None else last[None]
    return np.concatenate([first, next_obs[:-1]])


def differs(a: Any, b: Any, shape: tuple[int, ...]) -> NDArray[np.bool_]:
    """``(K, n_envs)``: where observations differ, NaN entries counting as equal to NaN."""
    if isinstance(a, dict):
        anywhere: NDArray[np.bool_] = np.logical_or.reduce(
            [differs(a[key], b[key], shape) for key in a]
        )
        return anywhere
    unequal = a != b
    if np.issubdtype(a.dtype, np.inexact):
        unequal &= ~(np.isnan(a) & np.isnan(b))
    return np.asarray(unequal.reshape(*shape, -1).any(axis=-1))


def space_argument(args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    """The observation space among a buffer's constructor arguments, for ``__new__`` to pick
    the dict variant: SB3 passes it second; pickle calls ``__new__`` with none (None then)."""
    return args[1] if len(args) > 1 else kwargs.get("observation_space")
