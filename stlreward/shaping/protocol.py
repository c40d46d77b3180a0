"""What reward delivery needs of a shaper: the :class:`Shaper` and :class:`Labeller` protocols.

:class:`~stlreward.shaping.PartialSignalRecorder` and the SB3 buffers accept any object with the
members of :class:`Shaper`, whatever its class: BHNR, the baselines of
:mod:`stlreward.shaping.baselines`, or a user's own. A shaper names the signals it reads, says how
a terminating step is rewarded, and builds a :class:`Labeller`, which decides after each batch of
steps which steps are complete and what they earn:

* :func:`~stlreward.shaping.labellers.slice_labeller` labels consecutive slices of
  ``partial_length`` steps, or a sliding window ahead of each step, from a function that rewards
  one partial signal (BHNR's :meth:`~stlreward.shaping.BHNR.rewards`);
* a reward read from the past only can be its own labeller, rewarding each step on arrival
  (:class:`~stlreward.shaping.CausalShaper`).

A cut of the stream (:meth:`~stlreward.shaping.PartialSignalRecorder.flush`) is labelled as an
episode end with neither flag: a batch of the cut sub-environments' newest steps, each ``ended``,
neither ``terminated`` nor ``truncated``.

Example:
    A user's own reward, from the past only: each step earns ``-|x|`` of the state it reached.

    >>> import numpy as np
    >>> from stlreward.shaping import PartialSignalRecorder
    >>> class Distance:
    ...     signals, vector_signals, needs_env_rewards = ("x",), frozenset(), False
    ...     memory, max_delay = 1, 0
    ...     def labeller(self, partial_length, sliding):
    ...         return self
    ...     def label(self, batch):
    ...         cells = np.arange(batch.env.size)
    ...         yield cells, -np.abs(batch.window(cells, 1)["x"]), 0
    ...     def resolve_terminal_reward(self):
    ...         return None
    >>> recorder = PartialSignalRecorder(Distance(), {"x": 0}, num_envs=2)
    >>> recorder.add(np.array([[0.5], [-2.0]]), [False, False], [False, False]).rewards.tolist()
    [-0.5, -2.0]
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from stlreward.shaping._history import Batch, Labels

__all__ = ["Batch", "Labeller", "Labels", "Shaper"]


class Labeller(Protocol):
    """Decides which steps are complete after a batch and computes their rewards."""

    @property
    def memory(self) -> int | None:
        """Samples a window reads, up to its last (None: the whole episode)."""

    @property
    def max_delay(self) -> int:
        """The most steps a reward waits for later samples (0: rewarded on arrival)."""

    def label(self, batch: Batch) -> Labels:
        """Rewards of the steps that the batch completes (see :data:`Labels`)."""


@runtime_checkable
class Shaper(Protocol):
    """A reward from signals, delivered by the recorder and the SB3 buffers.

    BHNR, every baseline of :mod:`stlreward.shaping.baselines` and a user's class with these
    members satisfy it (no base class needed; docs/shaping.md has a worked example).
    """

    @property
    def signals(self) -> tuple[str, ...]:
        """The signal names it reads (the signal map must provide each)."""

    @property
    def vector_signals(self) -> frozenset[str]:
        """Those of :attr:`signals` read as vectors; the others must be one number per step."""

    @property
    def needs_env_rewards(self) -> bool:
        """Whether labelling reads the environment's rewards (``Batch.env_rewards``)."""

    def labeller(self, partial_length: int | None, sliding: bool) -> Labeller:
        """The labeller of one delivery, for the recorder's ``partial_length`` and ``sliding``.

        Raises:
            ShapingError: the options do not apply to this shaper.
        """

    def resolve_terminal_reward(self) -> float | None:
        """The reward of a step that terminates its episode (None: the labeller's own).

        Raises:
            SemanticsError: the shaper's choice is undefined under its semantics.
        """
