"""What delivery hands a learner: the steps whose rewards became known (:class:`Delivery`, one
entry per step; :class:`ShapedStep` when iterated), from a
:class:`~stlreward.shaping.PartialSignalRecorder` or a :class:`~stlreward.shaping.RecorderGroup`."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["Delivery", "ShapedStep", "joined"]


class ShapedStep(NamedTuple):
    """One delivered step: its sub-environment, the caller's payload, its reward and flags."""

    env: int
    payload: Any
    reward: float
    terminated: bool
    truncated: bool


@dataclass(frozen=True)
class Delivery:
    """Steps whose rewards became known, as arrays of one entry per step (iterate for
    :class:`ShapedStep` tuples). From :meth:`PartialSignalRecorder.add`, each
    sub-environment's steps come oldest first; a batch groups them by partial signal."""

    envs: NDArray[np.intp]
    payloads: NDArray[np.object_]
    rewards: NDArray[np.float64]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]

    def __len__(self) -> int:
        return len(self.envs)

    def __iter__(self) -> Iterator[ShapedStep]:
        for i in range(len(self.envs)):
            yield ShapedStep(
                int(self.envs[i]),
                self.payloads[i],
                float(self.rewards[i]),
                bool(self.terminated[i]),
                bool(self.truncated[i]),
            )


def joined(parts: list[Delivery]) -> Delivery:
    """One delivery of the steps of ``parts``, in their order."""
    if not parts:
        return _EMPTY
    if len(parts) == 1:
        return parts[0]
    return Delivery(
        np.concatenate([part.envs for part in parts]),
        np.concatenate([part.payloads for part in parts]),
        np.concatenate([part.rewards for part in parts]),
        np.concatenate([part.terminated for part in parts]),
        np.concatenate([part.truncated for part in parts]),
    )


_EMPTY = Delivery(
    np.zeros(0, dtype=np.intp),
    np.zeros(0, dtype=object),
    np.zeros(0),
    np.zeros(0, dtype=bool),
    np.zeros(0, dtype=bool),
)
