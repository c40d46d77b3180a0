"""Naive oracles for reward delivery: plain loops over one sub-environment's steps."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from stlreward.shaping import BHNR

CARTPOLE_SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"
CARTPOLE_SIGNALS = {"x": 0, "x_dot": 1, "theta": 2}
CARTPOLE_DT = 0.02


def segment_rewards(
    shaper: BHNR, segment: Mapping[str, NDArray[np.float64]], length: int, sliding: bool
) -> NDArray[np.float64]:
    """BHNR rewards of one uninterrupted run of steps, one partial signal at a time.

    Slices: consecutive chunks of ``length`` from the run's start, each ``shaper.rewards(chunk)``.
    Sliding: step t gets ``shaper.rewards(x[t : t + length])[0]``.
    """
    steps = len(next(iter(segment.values())))
    out = np.empty(steps)
    starts = range(steps) if sliding else range(0, steps, length)
    for start in starts:
        chunk = {name: values[start : start + length] for name, values in segment.items()}
        rewards = shaper.rewards(chunk)
        if sliding:
            out[start] = rewards[0]
        else:
            out[start : start + length] = rewards
    return out


AT_CUT = -1


def delivery_steps(steps: int, length: int, sliding: bool) -> list[int]:
    """For each step of a run, the step of the run at whose arrival it is delivered, or AT_CUT
    where it is only complete when the run is cut (episode end, flush)."""
    out = []
    for t in range(steps):
        last = t + length - 1 if sliding else (t // length) * length + length - 1
        out.append(last if last < steps else AT_CUT)
    return out
