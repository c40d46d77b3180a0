"""Several reward recorders side by side, used as one over all their sub-environments.

A batched learner that trains agents on different rewards (the arms of a study: the
environment's reward for some, BHNR for others) steps one vector of sub-environments. A
:class:`RecorderGroup` gives each block of that vector its own
:class:`~stlreward.shaping.PartialSignalRecorder` (its shaper, τ_p, normalisation and
statistics) and answers like one recorder over their concatenation: sub-environment ``i`` of
the group is sub-environment ``i - start`` of the recorder whose block holds it.

Example:
    >>> import numpy as np, stlreward as sr
    >>> from stlreward.shaping import EnvReward, PartialSignalRecorder, RecorderGroup
    >>> bhnr = sr.BHNR("G(x < 1)", "classical", terminal_reward=None)
    >>> group = RecorderGroup([
    ...     PartialSignalRecorder(EnvReward(), {"x": 0}, num_envs=1),
    ...     PartialSignalRecorder(bhnr, {"x": 0}, num_envs=2, partial_length=1),
    ... ])
    >>> obs = np.array([[[0.5], [0.25], [0.75]]])          # one step of 3 sub-environments
    >>> delivery = group.add_steps(obs, np.zeros((1, 3), bool), np.zeros((1, 3), bool),
    ...                            env_rewards=np.array([[7.0, 0.0, 0.0]]))
    >>> delivery.envs.tolist(), delivery.rewards.tolist()
    ([0, 1, 2], [7.0, 0.75, 0.25])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from stlreward.errors import ShapingError, SignalShapeError, UsageError
from stlreward.shaping._checks import batch_steps, check_finite, step_payloads
from stlreward.shaping._history import Batch, History
from stlreward.shaping.delivery import Delivery, joined
from stlreward.shaping.recorder import PartialSignalRecorder

__all__ = ["RecorderGroup"]


class RecorderGroup:
    """Recorders of consecutive blocks of sub-environments, as one recorder.

    The group keeps one history of every sub-environment's samples and writes each batch of
    steps into it once; each recorder labels, normalises and counts the cells of its own block.
    So a group costs one recorder's bookkeeping per batch, plus each block's labelling, not
    one recorder's bookkeeping per block (the cost a lock-step learner's few steps at a time
    are dominated by). The recorders are the group's from then on: drive them through it.

    Args:
        recorders: one per block, in the order of the blocks. They read one observation layout:
            their signal maps must be equal.

    Raises:
        UsageError: no recorders, or signal maps that differ.
    """

    def __init__(self, recorders: Sequence[PartialSignalRecorder]) -> None:
        if not recorders:
            raise UsageError("RecorderGroup needs at least one recorder")
        self.recorders = list(recorders)
        self.signal_map = self.recorders[0].signal_map
        for k, recorder in enumerate(self.recorders):
            if recorder.signal_map.sources != self.signal_map.sources:
                raise UsageError(
                    f"recorder {k} of the group maps signals {recorder.signal_map.sources}, "
                    f"recorder 0 {self.signal_map.sources}: a group's recorders read one "
                    "observation layout, so their signal maps must be equal"
                )
        sizes = [recorder.num_envs for recorder in self.recorders]
        self.starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.intp)
        self.num_envs = int(self.starts[-1])
        self._blocks = [
            slice(int(start), int(stop))
            for start, stop in zip(self.starts[:-1], self.starts[1:], strict=True)
        ]
        # every block's signals, and as much of each episode as the longest-reaching labeller
        self._names = tuple(dict.fromkeys(n for r in self.recorders for n in r.signal_names))
        memories = [recorder.labeller.memory for recorder in self.recorders]
        self._memory = None if None in memories else max(m for m in memories if m is not None)
        self.reset()

    @property
    def max_delay(self) -> int:
        """The most steps any step waits for its reward."""
        return max(recorder.max_delay for recorder in self.recorders)

    @property
    def pending(self) -> NDArray[np.intp]:
        """Steps recorded but not yet delivered, per sub-environment: ``(num_envs,)``."""
        return self._history.open.copy()

    def add_steps(
        self,
        next_obs: ArrayLike | Mapping[str, ArrayLike],
        terminated: ArrayLike,
        truncated: ArrayLike,
        infos: Any = None,
        *,
        env_rewards: ArrayLike | None = None,
        payloads: ArrayLike | None = None,
    ) -> Delivery:
        """:meth:`PartialSignalRecorder.add_steps` over the whole group: every block's steps
        delivered as its recorder alone would, in group indices.

        Raises:
            UsageError: ``infos`` given: a block cannot be cut out of arbitrary infos, so a
                group's signal maps read observations only.
            SignalShapeError, SignalValueError, ShapingError: as the recorders' ``add_steps``.
        """
        if infos is not None:
            raise UsageError(
                "RecorderGroup reads observations only: infos cannot be split between its "
                "recorders (map signals to observation indices)"
            )
        shape = (batch_steps(next_obs), self.num_envs)
        signals = self.signal_map(next_obs, None, self._names)
        for name, value in signals.items():
            if value.shape[:2] != shape:
                raise SignalShapeError(
                    f"signal {name!r} has shape {value.shape}; leading shape {shape} (steps, "
                    f"the group's {self.num_envs} sub-environments) was expected"
                )
        ends = _per_step(terminated, "terminated", shape)
        cuts = _per_step(truncated, "truncated", shape)
        stepped = np.ones(shape, dtype=bool)
        check_finite(signals, stepped, self._steps)
        rewards = np.zeros(shape)
        for recorder, block in zip(self.recorders, self._blocks, strict=True):
            mine = {name: signals[name][:, block] for name in recorder.signal_names}
            recorder.check_ranks(mine, (shape[0], block.stop - block.start))
            given = None if env_rewards is None else np.asarray(env_rewards)[:, block]
            rewards[:, block] = recorder.observed(
                mine, stepped[:, block], ends[:, block], cuts[:, block], given
            )
        ids = step_payloads(payloads, self._steps, shape)
        batch = self._history.extend(signals, ids, stepped, ends, cuts, rewards)
        self._steps += shape[0]
        return self._delivered(batch)

    def flush(self, envs: ArrayLike | None = None, *, end_episodes: bool = False) -> Delivery:
        """:meth:`PartialSignalRecorder.flush` of the sub-environments ``envs`` (default: all),
        each by its own recorder."""
        history = self._history
        chosen = np.arange(self.num_envs) if envs is None else np.asarray(envs, np.intp).ravel()
        cut = chosen[history.open[chosen] > 0]
        delivery = self._delivered(history.cut(cut)) if cut.size else joined([])
        if end_episodes:
            history.length[chosen] = 0
            for recorder, block in zip(self.recorders, self._blocks, strict=True):
                mine = chosen[(chosen >= block.start) & (chosen < block.stop)] - block.start
                if recorder.statistics is not None and mine.size:
                    recorder.statistics.abandon(mine)
        return delivery

    def reset(self) -> None:
        """Forget every partial signal and episode history."""
        for recorder in self.recorders:
            recorder.reset()
        self._history = History(self.num_envs, self._memory)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)  # default payloads

    def _delivered(self, batch: Batch) -> Delivery:
        """Each block's cells of ``batch`` labelled by its recorder, in group indices."""
        parts = []
        for recorder, block in zip(self.recorders, self._blocks, strict=True):
            cells = np.flatnonzero((batch.env >= block.start) & (batch.env < block.stop))
            if cells.size:
                parts.append(recorder.delivered(batch.select(cells), block.start))
        return joined(parts)


def _per_step(value: ArrayLike, name: str, shape: tuple[int, int]) -> NDArray[np.bool_]:
    flags = np.asarray(value, dtype=bool)
    if flags.shape != shape:
        raise ShapingError(
            f"{name} needs shape {shape} (steps, the group's {shape[1]} sub-environments); "
            f"received shape {flags.shape}"
        )
    return flags
