"""Baseline rewards on the same delivery interfaces as BHNR, so experiments can swap them.

Each baseline's reward at step t reads only samples up to t, so it is delivered as soon as the
step arrives (no partial signal to wait for):

* :class:`EnvReward`: the environment's own reward.
* :class:`EpisodeRobustness`: the robustness of the whole episode, given at its last step and 0
  before (TLTL: Li, Vasile & Belta, "Reinforcement learning with temporal logic rewards").
* :class:`PastWindowRobustness`: the robustness of the last w steps, ``ρ(spec, x[t-w+1 : t+1])``
  at the window's start: the one number per step that public re-implementations hand out.

Pass any of them as ``shaper=`` wherever a :class:`~stlreward.shaping.BHNR` goes
(:class:`~stlreward.shaping.PartialSignalRecorder`, the SB3 buffers); ``partial_length`` is then
ignored.

Example:
    >>> import numpy as np
    >>> from stlreward.shaping import PastWindowRobustness, PartialSignalRecorder
    >>> shaper = PastWindowRobustness("G(x > 0)", window=2, semantics="classical",
    ...                               terminal_reward=None)
    >>> recorder = PartialSignalRecorder(shaper, {"x": 0}, num_envs=1)
    >>> [float(recorder.add(np.array([[x]]), [False], [False]).rewards[0]) for x in (3, 1, 2)]
    [3.0, 1.0, 1.0]
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from stlreward.errors import ShapingError
from stlreward.logic import Formula
from stlreward.semantics import Algebra
from stlreward.shaping._compiled import SpecShaper
from stlreward.shaping._history import Batch, Labels
from stlreward.shaping.protocol import Labeller
from stlreward.shaping.termination import (
    TerminalReward,
    check_terminal_reward,
    resolve_terminal_reward,
)

__all__ = ["CausalShaper", "EnvReward", "EpisodeRobustness", "PastWindowRobustness"]


class CausalShaper(ABC):
    """A reward whose value at step t reads samples up to t: rewarded on arrival.

    A causal shaper is its own :class:`~stlreward.shaping.protocol.Labeller`. Subclasses set
    :attr:`signals`, :attr:`memory` and :attr:`terminal_reward` and implement :meth:`label`,
    which rewards every step of a batch (each cell's own step).
    """

    memory: int | None = 1
    """Samples of the current episode the reward reads, up to t (None: the whole episode)."""
    terminal_reward: TerminalReward = None
    max_delay = 0
    needs_env_rewards = False

    @property
    def signals(self) -> tuple[str, ...]:
        """The signal names the reward reads (none by default)."""
        return ()

    @property
    def vector_signals(self) -> frozenset[str]:
        """The signals read as vectors (none by default)."""
        return frozenset()

    @abstractmethod
    def label(self, batch: Batch) -> Labels:
        """The reward of every cell's own step (see :data:`~stlreward.shaping._history.Labels`)."""

    def labeller(self, partial_length: int | None, sliding: bool) -> Labeller:
        """The shaper itself; ``partial_length`` does not apply.

        Raises:
            ShapingError: ``sliding`` is set (a BHNR option).
        """
        if sliding:
            raise ShapingError(
                f"sliding=True is a BHNR option; {self!r} rewards each step on arrival"
            )
        return self

    def resolve_terminal_reward(self) -> float | None:
        """The reward of a terminating step (None: the shaper's own reward).

        Raises:
            SemanticsError: ``terminal_reward="worst"``, which needs the semantics of a spec.
        """
        return resolve_terminal_reward(self.terminal_reward, None, repr(self))


class EnvReward(CausalShaper):
    """The environment's own reward, delivered unchanged (the vanilla arm of an experiment).

    Args:
        terminal_reward: see :mod:`stlreward.shaping.termination`; None keeps the env's reward.

    Example:
        >>> import numpy as np
        >>> from stlreward.shaping import EnvReward, PartialSignalRecorder
        >>> recorder = PartialSignalRecorder(EnvReward(), None, num_envs=2)
        >>> recorder.add(np.zeros((2, 4)), [False, True], [False, False],
        ...              env_rewards=[1.0, -10.0]).rewards.tolist()
        [1.0, -10.0]
    """

    needs_env_rewards = True

    def __init__(self, *, terminal_reward: TerminalReward = None) -> None:
        self.terminal_reward = check_terminal_reward(terminal_reward)

    def label(self, batch: Batch) -> Labels:
        yield np.arange(batch.env.size), batch.env_rewards[:, None], 0

    def __repr__(self) -> str:
        return "EnvReward()"


class _SpecShaper(SpecShaper, CausalShaper):
    """Shared by the baselines that evaluate a whole spec on a window of past samples."""

    def robustness_at_start(
        self, batch: Batch, cells: NDArray[np.intp], lengths: NDArray[np.intp]
    ) -> Labels:
        """Each cell's own step gets ``ρ(spec, window, 0)`` on the ``lengths`` samples ending
        at it."""
        # One evaluation of right-aligned windows covers every length (early episodes end at
        # many lengths, and the engine's per-call cost would dominate one call per length).
        for group, samples, start in batch.windows(cells, lengths, looks_back=self.plan.looks_back):
            values = self.plan(samples)[np.arange(group.size), start]
            yield group, self.finite(values[:, None]), 0


class EpisodeRobustness(_SpecShaper):
    """TLTL's episodic reward: 0 at every step, ``ρ(spec, episode, 0)`` at the episode's last.

    The last step is the one that terminates or truncates the episode; an episode cut short
    otherwise (a new ``learn()`` call resetting the environment) earns nothing.

    Args:
        spec: any formula (text or Formula), evaluated on the whole episode at its first step.
        semantics, dt, scales: as for :class:`~stlreward.shaping.BHNR`.
        nonfinite_reward: substituted where the robustness is ±∞.
        terminal_reward: None (default) keeps the episode's robustness at a terminating step.

    Example:
        >>> import numpy as np
        >>> from stlreward.shaping import EpisodeRobustness, PartialSignalRecorder
        >>> recorder = PartialSignalRecorder(EpisodeRobustness("G(x > 0)", "classical"),
        ...                                  {"x": 0}, num_envs=1)
        >>> [float(recorder.add(np.array([[x]]), [x == 2], [False]).rewards[0]) for x in (3, 1, 2)]
        [0.0, 0.0, 1.0]
    """

    memory = None

    def __init__(
        self,
        spec: str | Formula,
        semantics: str | Algebra = "filtering",
        dt: float = 1.0,
        *,
        nonfinite_reward: float = 0.0,
        terminal_reward: TerminalReward = None,
        scales: Mapping[str, float] | None = None,
    ) -> None:
        super().__init__(
            spec,
            semantics,
            dt,
            nonfinite_reward=nonfinite_reward,
            terminal_reward=terminal_reward,
            scales=scales,
        )

    def label(self, batch: Batch) -> Labels:
        running = np.flatnonzero(~batch.ended)
        if running.size:
            yield running, np.zeros((running.size, 1)), 0
        ending = np.flatnonzero(batch.ended)
        yield from self.robustness_at_start(batch, ending, batch.episode[ending])


class PastWindowRobustness(_SpecShaper):
    """The robustness of the last ``window`` steps: ``r[t] = ρ(spec, x[t-w+1 : t+1])`` at its start.

    The window is cut at the episode's start. This is the reward of public re-implementations:
    one number per step, describing a window in the past, never relabelling earlier steps.

    Args:
        spec: any formula (text or Formula), usually the whole ``G φ``.
        window: w, in steps.
        semantics, dt, scales, nonfinite_reward: as for :class:`~stlreward.shaping.BHNR`.
        terminal_reward: as for BHNR (default ``"worst"``), so that a comparison treats
            termination alike in both arms.

    Raises:
        ShapingError: ``window`` is not a positive integer.
    """

    def __init__(
        self,
        spec: str | Formula,
        window: int,
        semantics: str | Algebra = "filtering",
        dt: float = 1.0,
        *,
        nonfinite_reward: float = 0.0,
        terminal_reward: TerminalReward = "worst",
        scales: Mapping[str, float] | None = None,
    ) -> None:
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise ShapingError(f"window must be a positive number of steps, received {window!r}")
        super().__init__(
            spec,
            semantics,
            dt,
            nonfinite_reward=nonfinite_reward,
            terminal_reward=terminal_reward,
            scales=scales,
        )
        self.window = window
        self.memory = window

    def label(self, batch: Batch) -> Labels:
        cells = np.arange(batch.env.size)
        yield from self.robustness_at_start(batch, cells, np.minimum(batch.episode, self.window))
