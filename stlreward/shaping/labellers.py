"""Labellers that reward whole partial signals: slices, or a sliding window ahead of each step.

Both take the function that rewards one partial signal (BHNR's
:meth:`~stlreward.shaping.BHNR.rewards`, or a user's own): given samples of shape
``(n, c[, k])`` for n partial signals of c steps, it returns one reward per step, ``(n, c)``.
:func:`slice_labeller` builds the one a recorder's ``partial_length`` and ``sliding`` ask for.

Example:
    >>> import numpy as np
    >>> from stlreward.shaping import PartialSignalRecorder
    >>> class SliceMinimum:  # every step of a slice earns the slice's smallest x
    ...     signals, vector_signals, needs_env_rewards = ("x",), frozenset(), False
    ...     def rewards(self, partial):
    ...         x = partial["x"]
    ...         return np.broadcast_to(x.min(axis=-1, keepdims=True), x.shape)
    ...     def labeller(self, partial_length, sliding):
    ...         return slice_labeller(self.rewards, partial_length, sliding)
    ...     def resolve_terminal_reward(self):
    ...         return None
    >>> recorder = PartialSignalRecorder(SliceMinimum(), {"x": 0}, partial_length=2)
    >>> [recorder.add(np.array([[x]]), [False], [False]).rewards.tolist() for x in (3.0, 1.0)]
    [[], [1.0, 1.0]]
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from stlreward.errors import ShapingError, STLError
from stlreward.shaping._history import Batch, Labels, by_length
from stlreward.shaping.protocol import Labeller

__all__ = ["PartialRewards", "Slices", "Sliding", "slice_labeller"]

PartialRewards = Callable[[Mapping[str, NDArray[np.float64]]], NDArray[np.float64]]
"""Rewards of n partial signals of c steps: samples ``(n, c[, k])`` to rewards ``(n, c)``."""


class Slices:
    """Consecutive slices of ``length`` steps: a slice is rewarded when it ends.

    A slice ends after ``length`` steps, where its episode ends, or where the stream is cut.
    """

    def __init__(self, rewards: PartialRewards, length: int) -> None:
        self.rewards = rewards
        self.length = length
        self.memory = length
        self.max_delay = length - 1

    def label(self, batch: Batch) -> Labels:
        """Rewards of the slices the batch ends, each from one window of exactly its steps."""
        closing = np.flatnonzero(batch.ended | (batch.run % self.length == self.length - 1))
        yield from self._whole(batch, closing, batch.run[closing] % self.length + 1)

    def _whole(self, batch: Batch, cells: NDArray[np.intp], counts: NDArray[np.intp]) -> Labels:
        """The ``counts`` steps ending at each cell, rewarded from one window of exactly them."""
        for count, group in by_length(cells, counts):
            yield group, self.rewarded(batch.window(group, count), group.size, count), count - 1

    def rewarded(
        self, window: Mapping[str, NDArray[np.float64]], n: int, c: int
    ) -> NDArray[np.float64]:
        """The rewards function's ``(n, c)`` rewards of ``window``, checked where they return
        (the recorder checks finiteness, and names the step).

        Raises:
            ShapingError: the function raised, or returned anything but a real array of shape
                ``(n, c)``.
        """
        try:
            out = self.rewards(window)
        except STLError:
            raise
        except Exception as error:  # the user's function, named
            raise ShapingError(
                f"{_name(self.rewards)} raised {type(error).__name__}: {error} on {n} partial "
                f"signals of {c} steps"
            ) from error
        if type(out) is np.ndarray and out.shape == (n, c) and out.dtype.kind == "f":
            return out
        if isinstance(out, np.ndarray) and out.shape == (n, c) and out.dtype.kind in "iu":
            return out.astype(np.float64)
        what = (
            f"shape {out.shape}, dtype {out.dtype}"
            if isinstance(out, np.ndarray)
            else (f"a {type(out).__name__}")
        )
        raise ShapingError(
            f"{_name(self.rewards)} returned {what} for {n} partial signals of {c} steps; "
            f"expected a float array of shape ({n}, {c}), one reward per step"
        )


class Sliding(Slices):
    """A window of ``length`` steps ahead of each step, cut at the episode's end (or a cut)."""

    def label(self, batch: Batch) -> Labels:
        """Rewards of the steps whose window the batch fills or cuts."""
        # A window fills at the cell `length - 1` steps after its step ...
        full = np.flatnonzero(~batch.ended & (batch.run >= self.length - 1))
        if full.size:
            window = batch.window(full, self.length)
            yield full, self.rewarded(window, full.size, self.length)[:, :1], self.length - 1
        # ... or is cut short by the episode's end, which completes every open step.
        ending = np.flatnonzero(batch.ended)
        yield from self._whole(batch, ending, np.minimum(batch.run[ending], self.length - 1) + 1)


def _name(function: object) -> str:
    owner = getattr(function, "__self__", None)
    name = getattr(function, "__qualname__", None) or type(function).__name__
    return (
        f"the rewards function {name} of {owner!r}"
        if owner is not None
        else (f"the rewards function {name}")
    )


def slice_labeller(rewards: PartialRewards, partial_length: int | None, sliding: bool) -> Labeller:
    """:class:`Sliding` if ``sliding``, else :class:`Slices`, of ``partial_length`` steps.

    Raises:
        ShapingError: ``partial_length`` is not a positive integer.
    """
    if (
        isinstance(partial_length, bool)
        or not isinstance(partial_length, int | np.integer)
        or partial_length < 1
    ):
        raise ShapingError(
            "delivery by partial signals needs partial_length, the paper's τ_p: a positive "
            f"number of steps (its cart-pole uses 15), received {partial_length!r}"
        )
    return (Sliding if sliding else Slices)(rewards, int(partial_length))
