"""The per-sub-environment history that reward delivery reads.

A :class:`History` keeps, for each of ``n`` sub-environments, a ring of its newest samples
(the signals and the caller's payloads) and how many of its newest steps have no reward yet
(``open``). Steps arrive in batches of K steps (one step is a batch of one); :meth:`extend`
writes a batch and describes each of its *cells* (an active (step, sub-env) pair) by where it
stands in its episode and in its open run. A *labeller*
(:class:`~stlreward.shaping.protocol.Labeller`) then names, with a few vectorised operations for
the whole batch, the cells at which steps become complete and their rewards, so a batch costs the
same few NumPy calls whatever K is. A cut of the stream (:meth:`History.cut`) is a batch too.

Only a sub-environment's newest step can end its episode, and a step that ends one is
rewarded at once, so termination flags and environment rewards need no ring.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Batch", "History", "Labels", "by_length"]

IntArray = NDArray[np.intp]
FloatArray = NDArray[np.float64]
Labels = Iterator[tuple[IntArray, FloatArray, int]]
"""``(cells, rewards, back)`` triples: ``rewards`` has shape ``(len(cells), c)`` and rewards,
for each cell, the c consecutive steps of its sub-environment that start ``back`` steps before
the cell's own step (``back = c - 1``: the c steps ending at the cell; ``back = 0, c = 1``: the
cell's own step)."""

_GROWABLE_START = 64


@dataclass(frozen=True)
class Batch:
    """The cells of one batch, in time order, each described by one entry per array.

    Attributes:
        env: the cell's sub-environment.
        column: the ring column of the cell's sample.
        run: the cell's position in its open run (0-based): the steps since the episode's
            start or the last cut, counting the steps still open before the batch.
        episode: the samples of the cell's episode up to and including the cell.
        ended: the cell's step ends its episode (termination or truncation).
        terminated, truncated: how.
        env_rewards: the environment's reward of the cell's step.
    """

    history: History
    env: IntArray
    column: IntArray
    run: IntArray
    episode: IntArray
    ended: NDArray[np.bool_]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    env_rewards: FloatArray

    def select(self, cells: IntArray | slice) -> Batch:
        """The batch of ``cells`` only (still in time order if ``cells`` is increasing)."""
        return Batch(
            self.history,
            self.env[cells],
            self.column[cells],
            self.run[cells],
            self.episode[cells],
            self.ended[cells],
            self.terminated[cells],
            self.truncated[cells],
            self.env_rewards[cells],
        )

    def window(self, cells: IntArray, length: int) -> dict[str, FloatArray]:
        """The ``length`` samples ending at each of ``cells``: ``(len(cells), length, ...)``."""
        return self.history.window(self.env[cells], self.column[cells], length)

    def aligned(self, cells: IntArray, lengths: IntArray) -> dict[str, FloatArray]:
        """The ``lengths[i]`` samples ending at each of ``cells``, right-aligned in windows of
        the longest length and padded in front with each window's first sample.

        One evaluation of a spec that does not look back covers every length at once: row i's
        values from column ``width - lengths[i]`` on are those of its own samples. (The padding
        repeats a sample of the row, not older ring contents, so sums over windows of the
        running-sum algebras stay in the magnitude of the row's own values.)
        """
        return self.history.aligned(self.env[cells], self.column[cells], lengths)

    def windows(
        self, cells: IntArray, lengths: IntArray, *, looks_back: bool
    ) -> Iterator[tuple[IntArray, dict[str, FloatArray], IntArray]]:
        """The ``lengths`` samples ending at each of ``cells``, in as few arrays as the spec
        allows: one of right-aligned windows (:meth:`aligned`) for a spec that does not look
        back, else one per length (padding would change a look-back spec's values).

        Yields:
            ``(group, samples, start)``: cells, their windows, and for each the column where
            its own samples begin (its value at its first step is read there).
        """
        if cells.size == 0:
            return
        if not looks_back:
            yield cells, self.aligned(cells, lengths), lengths.max() - lengths
            return
        for length, group in by_length(cells, lengths):
            yield group, self.window(group, length), np.zeros(group.size, np.intp)


class History:
    """Rings of shape ``(n_envs, capacity)`` holding each sub-environment's newest samples.

    Args:
        n_envs: sub-environments.
        memory: samples kept per sub-environment (None: whole episodes). The rings start small
            and grow to what is written, up to ``memory`` (or the episode) plus a batch.
        payloads: keep the caller's payloads too (a reader of samples only does without).

    Attributes:
        count: ``(n,)`` samples written so far (the newest is in column ``(count-1) % capacity``).
        open: ``(n,)`` newest steps without a reward.
        length: ``(n,)`` samples of the current episode so far.
        payloads: ``(n, capacity)`` objects, or None without payloads.
    """

    def __init__(self, n_envs: int, memory: int | None, *, payloads: bool = True) -> None:
        self.n_envs = n_envs
        self.memory = memory
        # Sized by what is used: a ring grows (doubling) to what its windows reach, so a
        # memory of 10**9 steps costs only the samples written.
        self.capacity = _GROWABLE_START if memory is None else min(memory, _GROWABLE_START)
        self.samples: dict[str, FloatArray] = {}
        self.payloads: NDArray[Any] | None = (
            np.empty((n_envs, self.capacity), dtype=object) if payloads else None
        )
        self._grids: dict[tuple[int, ...], tuple[IntArray, IntArray]] = {}
        self.count = np.zeros(n_envs, dtype=np.intp)
        self.open = np.zeros(n_envs, dtype=np.intp)
        self.length = np.zeros(n_envs, dtype=np.intp)

    def extend(
        self,
        signals: Mapping[str, FloatArray],
        payloads: NDArray[Any] | None,
        active: NDArray[np.bool_],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        env_rewards: FloatArray,
    ) -> Batch:
        """Write a batch; every argument has leading shape ``(K, n)`` (signals ``(K, n, ...)``)."""
        every = bool(active.all())  # the usual case, with cheaper indexing below
        if every:
            ks, es = self._grid(active.shape)
            steps = np.broadcast_to(np.arange(active.shape[0])[:, None], active.shape)
            ended = terminated | truncated
        else:
            ks, es = np.nonzero(active)  # cells in time order
            steps = np.cumsum(active, axis=0) - 1  # each cell's index among its env's steps
            ended = (terminated | truncated) & active
        added = steps[-1] + 1
        # Windows ending at a batch's first cells reach back `memory` samples, and those of a
        # whole-episode reward back to the episode's start: keep them from being overwritten.
        # (No window reaches before the first sample written.)
        reach = self.length if self.memory is None else np.minimum(self.memory, self.count)
        needed = int((np.maximum(reach, self.open) + added).max())
        while needed > self.capacity:
            self._grow()
        index = ks if every else steps[ks, es]
        columns = (self.count[es] + index) % self.capacity

        def cells(values: NDArray[Any]) -> NDArray[Any]:
            """``values`` (leading shape ``(K, n)``) at the cells, in time order."""
            return values.reshape(-1, *values.shape[2:]) if every else values[ks, es]

        for name, values in signals.items():
            ring = self.samples.get(name)
            if ring is None:
                ring = np.zeros((self.n_envs, self.capacity, *values.shape[2:]))
                self.samples[name] = ring
            ring[es, columns] = cells(values)
        if self.payloads is not None and payloads is not None:
            self.payloads[es, columns] = cells(payloads)
        # The step index of each env's last end before each cell (-1: none in this batch).
        ends = np.where(ended, steps, -1)
        before = np.vstack([np.full((1, self.n_envs), -1), np.maximum.accumulate(ends)[:-1]])
        last_end = cells(before)
        batch = Batch(
            history=self,
            env=es,
            column=columns,
            run=np.where(last_end >= 0, index - last_end - 1, self.open[es] + index),
            episode=np.where(last_end >= 0, index - last_end, self.length[es] + index + 1),
            ended=cells(ended),
            terminated=cells(terminated),
            truncated=cells(truncated),
            env_rewards=cells(env_rewards),
        )
        self.count += added
        self.open += added
        # An env's episode length after the batch is that of its last cell (0 if it ended).
        if every:
            stepped, cell = slice(None), es.size - self.n_envs + np.arange(self.n_envs)
        else:
            last = np.zeros(self.n_envs, dtype=np.intp)
            last[es] = np.arange(es.size)  # later cells overwrite earlier ones
            stepped = added > 0
            cell = last[stepped]
        self.length[stepped] = np.where(batch.ended[cell], 0, batch.episode[cell])
        return batch

    def _grid(self, shape: tuple[int, ...]) -> tuple[IntArray, IntArray]:
        """``np.nonzero`` of an all-true ``shape`` array: every cell, in time order."""
        grid = self._grids.get(shape)
        if grid is None:
            ks, es = np.indices(shape).reshape(2, -1)
            grid = self._grids[shape] = (ks.astype(np.intp), es.astype(np.intp))
        return grid

    def settle(self) -> None:
        """Mark every written step as rewarded, for a reader that delivers no rewards (episode
        statistics): no run stays open, so the rings keep to an episode's length."""
        self.open[:] = 0

    def cut(self, envs: IntArray) -> Batch:
        """The newest step of each of ``envs`` as a batch that ends its open run with neither
        flag, so that a labeller rewards a cut of the stream as it would an episode's end."""
        flags = np.zeros(envs.size, dtype=bool)
        return Batch(
            history=self,
            env=envs,
            column=self.newest(envs),
            run=self.open[envs] - 1,
            episode=self.length[envs].copy(),
            ended=np.ones(envs.size, dtype=bool),
            terminated=flags,
            truncated=flags,
            env_rewards=np.zeros(envs.size),
        )

    def window(self, envs: IntArray, ends: IntArray, length: int) -> dict[str, FloatArray]:
        """For each ``envs[i]``, its ``length`` samples ending at column ``ends[i]``."""
        cols = (ends[:, None] - (length - 1) + np.arange(length)) % self.capacity
        rows = envs[:, None]
        return {name: ring[rows, cols] for name, ring in self.samples.items()}

    def aligned(self, envs: IntArray, ends: IntArray, lengths: IntArray) -> dict[str, FloatArray]:
        """:meth:`Batch.aligned` for ``envs[i]``'s samples ending at column ``ends[i]``."""
        width = int(lengths.max())
        # position j of row i reads the row's own sample max(j - pad_i, 0), pad_i = width - L_i
        own = np.maximum(np.arange(width) - (width - lengths)[:, None], 0)
        cols = (ends[:, None] - (lengths[:, None] - 1) + own) % self.capacity
        rows = envs[:, None]
        return {name: ring[rows, cols] for name, ring in self.samples.items()}

    def newest(self, envs: IntArray) -> IntArray:
        """The ring column of each of ``envs``' newest sample."""
        return (self.count[envs] - 1) % self.capacity

    def _grow(self) -> None:
        # Unroll each ring oldest-first into one twice as long.
        old = self.capacity
        cols = (self.count[:, None] - old + np.arange(old)) % old
        rows = np.arange(self.n_envs)[:, None]
        self.capacity = 2 * old

        def grown(ring: NDArray[Any]) -> NDArray[Any]:
            new = np.zeros((self.n_envs, self.capacity, *ring.shape[2:]), dtype=ring.dtype)
            new[:, :old] = ring[rows, cols]
            return new

        self.samples = {name: grown(ring) for name, ring in self.samples.items()}
        if self.payloads is not None:
            self.payloads = grown(self.payloads)
        self.count[:] = old


def by_length(cells: IntArray, lengths: IntArray) -> Iterator[tuple[int, IntArray]]:
    """Split ``cells`` into groups of one window length, so each group is one evaluation."""
    if cells.size == 0:
        return
    first = lengths[0]
    if (lengths == first).all():
        yield int(first), cells
        return
    for length in np.unique(lengths):
        yield int(length), cells[lengths == length]
