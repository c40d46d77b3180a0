"""The per-sub-environment history that reward delivery reads, and the labeller protocol.

A :class:`History` keeps, for each of ``n`` sub-environments, a ring of its newest samples in
the current episode (the signals and the caller's payload) and how many of its newest steps
have no reward yet (``open``). A *labeller* looks at it after each new step and rewards the
oldest open steps of the sub-environments whose rewards are complete. Rewards are batched over
sub-environments whose windows have one length, so lockstep vector environments cost one
evaluation per step at most.

Only a sub-environment's newest step can end its episode, and such a step is rewarded at once,
so termination flags and environment rewards need no ring: they are those of the current step.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["History", "Labeller", "Labels", "by_length"]

IntArray = NDArray[np.intp]
FloatArray = NDArray[np.float64]
Labels = Iterator[tuple[IntArray, FloatArray]]
"""``(envs, rewards)`` pairs: ``rewards[i, j]`` is the reward of the j-th oldest open step of
``envs[i]``; shape ``(len(envs), k)`` rewards the k oldest open steps of each."""

_GROWABLE_START = 64


class Labeller(Protocol):
    """Decides which open steps are complete and computes their rewards."""

    @property
    def memory(self) -> int | None:
        """Samples of the current episode it reads, up to the newest (None: all of them)."""

    @property
    def max_delay(self) -> int:
        """The most steps a reward waits for later samples (0: rewarded on arrival)."""

    def label(self, history: History) -> Labels:
        """Rewards of the open steps that are complete now (see :data:`Labels`)."""


class History:
    """Rings of shape ``(n_envs, capacity)`` holding each sub-environment's newest samples.

    Attributes:
        open: ``(n,)`` newest steps without a reward.
        length: ``(n,)`` samples of the current episode held (at most ``capacity``).
        cut: ``(n,)`` whether the sub-environment's samples stop after its newest one (episode
            end, or a boundary such as the end of a rollout): its open steps must be rewarded.
        any_cut: whether ``cut`` has any True entry (saves labellers a pass over it).
        episode_end: ``(n,)`` whether the newest sample ends the episode.
        env_rewards: ``(n,)`` the environment's rewards of the newest step.
    """

    def __init__(self, n_envs: int, memory: int | None) -> None:
        self.n_envs = n_envs
        self.growable = memory is None
        self.capacity = _GROWABLE_START if memory is None else memory
        self.samples: dict[str, NDArray[np.float64]] = {}
        self.payloads = np.empty((n_envs, self.capacity), dtype=object)
        self.cursor = np.zeros(n_envs, dtype=np.intp)  # the column the next sample goes to
        self.lockstep = True  # every cursor equal (no sub-env skipped a step)
        self.open = np.zeros(n_envs, dtype=np.intp)
        self.length = np.zeros(n_envs, dtype=np.intp)
        self.cut = np.zeros(n_envs, dtype=bool)
        self.any_cut = False
        self.episode_end = np.zeros(n_envs, dtype=bool)
        self.env_rewards = np.zeros(n_envs)

    def append(
        self,
        envs: IntArray | None,
        samples: Mapping[str, NDArray[np.float64]],
        payloads: NDArray[np.object_] | Any,
    ) -> None:
        """Add one step for each of ``envs`` (None: every sub-environment).

        Args:
            envs: the sub-environments that stepped.
            samples: name to one sample per sub-environment, ``(n, ...)``.
            payloads: one object per sub-environment (an object array of shape ``(n,)``), or
                any other value, stored for every one.
        """
        if self.growable and (self.length >= self.capacity).any():
            self._grow()
        per_env = isinstance(payloads, np.ndarray)
        if envs is None and self.lockstep:
            # Every sub-env writes the same column: plain indexing, the common fast path.
            column = int(self.cursor[0])
            for name, sample in samples.items():
                self._ring(name, sample)[:, column] = sample
            self.payloads[:, column] = payloads
            self.cursor.fill((column + 1) % self.capacity)
            self.length += 1
            self.open += 1
        else:
            envs = np.arange(self.n_envs) if envs is None else envs
            cols = self.cursor[envs]
            for name, sample in samples.items():
                self._ring(name, sample)[envs, cols] = sample[envs]
            self.payloads[envs, cols] = payloads[envs] if per_env else payloads
            self.cursor[envs] = (cols + 1) % self.capacity
            self.lockstep = bool((self.cursor == self.cursor[0]).all())
            self.length[envs] += 1
            self.open[envs] += 1
        np.minimum(self.length, self.capacity, out=self.length)

    def _ring(self, name: str, sample: NDArray[np.float64]) -> NDArray[np.float64]:
        ring = self.samples.get(name)
        if ring is None:
            ring = self.samples[name] = np.zeros((self.n_envs, self.capacity, *sample.shape[1:]))
        return ring

    def columns(self, envs: IntArray, back: IntArray | int, count: int) -> IntArray:
        """Ring columns, shape ``(len(envs), count)``, starting ``back`` samples before the
        newest's successor: ``back=L, count=L`` gives the last L samples, oldest first."""
        start = self.cursor[envs, None] - np.reshape(back, (-1, 1))
        return (start + np.arange(count)) % self.capacity  # type: ignore[no-any-return]

    def window(self, envs: IntArray, length: int) -> dict[str, NDArray[np.float64]]:
        """The last ``length`` samples of each of ``envs``: ``(len(envs), length, ...)``."""
        cols = self.columns(envs, length, length)
        rows = envs[:, None]
        return {name: ring[rows, cols] for name, ring in self.samples.items()}

    def end_episodes(self, envs: IntArray) -> None:
        """Forget the episode history of ``envs`` (their open steps must be rewarded)."""
        assert not self.open[envs].any(), "an episode ended with steps left unrewarded"
        self.length[envs] = 0

    def _grow(self) -> None:
        # Unroll each ring oldest-first into one twice as long.
        old = self.capacity
        every = np.arange(self.n_envs)
        cols, rows = self.columns(every, old, old), every[:, None]
        self.capacity = 2 * old

        def grown(ring: NDArray[Any]) -> NDArray[Any]:
            new = np.zeros((self.n_envs, self.capacity, *ring.shape[2:]), dtype=ring.dtype)
            new[:, :old] = ring[rows, cols]
            return new

        self.samples = {name: grown(ring) for name, ring in self.samples.items()}
        self.payloads = grown(self.payloads)
        self.cursor[:] = old
        self.lockstep = True


def by_length(envs: IntArray, lengths: IntArray) -> Iterator[tuple[int, IntArray]]:
    """Split ``envs`` into groups of one window length, so each group is one evaluation."""
    if envs.size == 0:
        return
    first = lengths[0]
    if (lengths == first).all():
        yield int(first), envs
        return
    for length in np.unique(lengths):
        yield int(length), envs[lengths == length]
