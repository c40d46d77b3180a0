"""The per-sub-environment history that reward delivery reads, and the labeller protocol.

A :class:`History` keeps, for each of ``n`` sub-environments, a ring of its newest samples in
the current episode (signals, environment reward, the caller's payload, termination flags) and
how many of its newest steps have no reward yet (``open``). A *labeller* looks at it after each
new step and rewards the oldest open steps of the sub-environments whose rewards are complete.
Rewards are batched over sub-environments whose windows have one length, so lockstep vector
environments cost one evaluation per step at most.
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
        episode_end: ``(n,)`` whether the newest sample ends the episode.
    """

    def __init__(self, n_envs: int, memory: int | None) -> None:
        self.n_envs = n_envs
        self.growable = memory is None
        self.capacity = _GROWABLE_START if memory is None else memory
        self.samples: dict[str, NDArray[np.float64]] = {}
        self.env_rewards = np.zeros((n_envs, self.capacity))
        self.payloads = np.empty((n_envs, self.capacity), dtype=object)
        self.terminated = np.zeros((n_envs, self.capacity), dtype=bool)
        self.truncated = np.zeros((n_envs, self.capacity), dtype=bool)
        self.cursor = np.zeros(n_envs, dtype=np.intp)  # the column the next sample goes to
        self.open = np.zeros(n_envs, dtype=np.intp)
        self.length = np.zeros(n_envs, dtype=np.intp)
        self.cut = np.zeros(n_envs, dtype=bool)
        self.episode_end = np.zeros(n_envs, dtype=bool)

    def append(
        self,
        envs: IntArray,
        samples: Mapping[str, NDArray[np.float64]],
        env_rewards: FloatArray,
        payloads: NDArray[np.object_],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
    ) -> None:
        """Add one step for each of ``envs``; the other arguments have one row per sub-env."""
        if self.growable and (self.length[envs] >= self.capacity).any():
            self._grow()
        cols = self.cursor[envs]
        for name, sample in samples.items():
            if name not in self.samples:
                self.samples[name] = np.zeros((self.n_envs, self.capacity, *sample.shape[1:]))
            self.samples[name][envs, cols] = sample[envs]
        self.env_rewards[envs, cols] = env_rewards[envs]
        self.payloads[envs, cols] = payloads[envs]
        self.terminated[envs, cols] = terminated[envs]
        self.truncated[envs, cols] = truncated[envs]
        self.cursor[envs] = (cols + 1) % self.capacity
        self.length[envs] = np.minimum(self.length[envs] + 1, self.capacity)
        self.open[envs] += 1
        # Holds while the labeller's max_delay is below its memory (checked by the recorder).
        assert (self.open <= self.capacity).all(), "open steps were overwritten"

    def columns(self, envs: IntArray, start_back: IntArray | int, count: int) -> IntArray:
        """Ring columns, shape ``(len(envs), count)``, from ``start_back`` samples before the
        newest's successor: ``start_back=L, count=L`` gives the last L samples, oldest first."""
        back = np.reshape(start_back, (-1, 1))
        return (self.cursor[envs, None] - back + np.arange(count)) % self.capacity  # type: ignore[no-any-return]

    def window(self, envs: IntArray, length: int) -> dict[str, NDArray[np.float64]]:
        """The last ``length`` samples of each of ``envs``: ``(len(envs), length, ...)``."""
        cols = self.columns(envs, length, length)
        rows = envs[:, None]
        return {name: ring[rows, cols] for name, ring in self.samples.items()}

    def newest_env_rewards(self, envs: IntArray) -> FloatArray:
        """The environment's reward of each of ``envs``' newest step: ``(len(envs),)``."""
        return self.env_rewards[envs, (self.cursor[envs] - 1) % self.capacity]  # type: ignore[no-any-return]

    def end_episodes(self, envs: IntArray) -> None:
        """Forget the episode history of ``envs`` (their open steps must be rewarded)."""
        assert not self.open[envs].any(), "an episode ended with steps left unrewarded"
        self.length[envs] = 0

    def _grow(self) -> None:
        # Unroll each ring oldest-first into one twice as long.
        old = self.capacity
        cols = self.columns(np.arange(self.n_envs), old, old)
        rows = np.arange(self.n_envs)[:, None]
        self.capacity = 2 * old

        def grown(ring: NDArray[Any]) -> NDArray[Any]:
            new = np.zeros((self.n_envs, self.capacity, *ring.shape[2:]), dtype=ring.dtype)
            if ring.dtype == object:
                new.fill(None)
            new[:, :old] = ring[rows, cols]
            return new

        self.samples = {name: grown(ring) for name, ring in self.samples.items()}
        self.env_rewards, self.payloads = grown(self.env_rewards), grown(self.payloads)
        self.terminated, self.truncated = grown(self.terminated), grown(self.truncated)
        self.cursor[:] = old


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
