"""Statistics across seeds: means with 95 % confidence intervals, and learning curves on a grid.

Example:
    >>> from stlreward.experiments.stats import mean_ci
    >>> m, lo, hi = mean_ci([1.0, 2.0, 3.0])
    >>> round(m, 3), round(lo, 3), round(hi, 3)
    (2.0, -0.484, 4.484)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["mean_ci", "band", "step_curve", "moving_average"]

Array = NDArray[np.float64]


def mean_ci(values: ArrayLike, confidence: float = 0.95) -> tuple[float, float, float]:
    """Mean and the two ends of its Student-t confidence interval (NaN ends for one value).

    Args:
        values: one number per seed; NaNs are ignored.
        confidence: the interval's coverage.

    Returns:
        ``(mean, low, high)``.
    """
    from scipy import stats  # type: ignore[import-untyped]

    data = np.asarray(values, dtype=np.float64)
    data = data[~np.isnan(data)]
    if data.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(data.mean())
    if data.size == 1:
        return mean, math.nan, math.nan
    half = float(stats.t.ppf(0.5 + confidence / 2, data.size - 1) * stats.sem(data))
    return mean, mean - half, mean + half


def band(curves: Array, confidence: float = 0.95) -> tuple[Array, Array, Array]:
    """Mean and confidence band over seeds of curves sampled on one grid.

    Args:
        curves: shape ``(seeds, grid)``; NaN where a seed has no value yet.

    Returns:
        ``(mean, low, high)``, each of shape ``(grid,)``.
    """
    columns = [mean_ci(curves[:, j], confidence) for j in range(curves.shape[1])]
    mean, low, high = (np.array(part) for part in zip(*columns, strict=True))
    return mean, low, high


def moving_average(values: ArrayLike, window: int) -> Array:
    """Mean of each value and the ``window - 1`` before it (fewer at the start)."""
    data = np.asarray(values, dtype=np.float64)
    if data.size == 0:
        return data
    sums = np.cumsum(np.insert(data, 0, 0.0))
    ends = np.arange(1, data.size + 1)
    starts = np.maximum(ends - window, 0)
    out: Array = (sums[ends] - sums[starts]) / (ends - starts)
    return out


def step_curve(at: ArrayLike, values: ArrayLike, grid: ArrayLike) -> Array:
    """The last value recorded at or before each grid point (NaN before the first).

    Args:
        at: increasing positions of the records (e.g. the env step an episode ended at).
        values: the recorded values.
        grid: where to read the curve.
    """
    at_ = np.asarray(at, dtype=np.float64)
    values_ = np.asarray(values, dtype=np.float64)
    index = np.searchsorted(at_, np.asarray(grid, dtype=np.float64), side="right") - 1
    out = np.where(index >= 0, values_[np.clip(index, 0, None)] if values_.size else np.nan, np.nan)
    return out.astype(np.float64)
