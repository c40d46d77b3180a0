"""What every case study logs and reports of its runs, whichever learner trains them.

* :func:`summary`, :func:`steps_to_solve`, :func:`write_rows`: per-episode metrics to one
  number each, "solved" over consecutive evaluations, CSV rows.
* :class:`EpisodeLog`: ``episodes.csv`` for the vectorised learners (what
  :class:`~stlreward.integrations.sb3.callbacks.EpisodeLogger` writes for SB3).
* :class:`SpecLog`: ``stl.csv``, what each learner was trained on and how its training episodes
  did under the spec, window by window (:class:`~stlreward.shaping.RewardStatistics`; what
  :class:`~stlreward.integrations.sb3.STLLoggerCallback` records for SB3).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlreward.experiments.efficiency import first_step
from stlreward.experiments.records import write_text_atomic
from stlreward.experiments.report import SPEC_LOG
from stlreward.shaping import RewardStatistics

__all__ = [
    "EpisodeLog",
    "Metrics",
    "SpecLog",
    "steps_to_solve",
    "summary",
    "write_rows",
]

Metrics = Mapping[str, NDArray[np.float64]]
"""Per-episode metrics: name to an array of shape ``(episodes,)``."""


def summary(metrics: Metrics) -> dict[str, float]:
    """The mean over episodes of each metric, ignoring NaN.

    A metric may be undefined for some episodes (NaN, e.g. the time to reach a goal never
    reached): its mean is over the others, and NaN if it is undefined for all.
    """
    means = {}
    for key, values in metrics.items():
        defined = values[~np.isnan(values)]
        means[key] = float(defined.mean()) if defined.size else math.nan
    return means


def steps_to_solve(
    rows: Sequence[Mapping[str, float]], key: str, threshold: float, consecutive: int
) -> float | None:
    """The ``step`` of the first of ``consecutive`` evaluations in a row with ``key >= threshold``.

    One good evaluation can be luck (docs/design.md: single evaluations swing widely), so solving
    takes several in a row. None if the runs never did (:func:`efficiency.first_step`).
    """
    steps = np.array([row["step"] for row in rows])
    return first_step(steps, np.array([row[key] for row in rows]), threshold, consecutive)


def write_rows(path: Path, rows: Sequence[Mapping[str, float]]) -> None:
    """Write dict rows as CSV with a header, atomically (readers see the old file or the new;
    not synced to disk: a log, rewritten as it grows).

    The columns are every key of any row, in the order first seen; a row without a key leaves
    its cell empty.
    """
    columns = list(dict.fromkeys(key for row in rows for key in row))
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=columns)
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(path, text.getvalue(), durable=False)


class EpisodeLog:
    """``episodes.csv`` of a run: ``step,length,return`` per finished training episode, flushed
    as it comes (the same file as :class:`~stlreward.integrations.sb3.callbacks.EpisodeLogger`)."""

    def __init__(self, path: Path) -> None:
        self._file = open(path, "w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["step", "length", "return"])

    def write(self, step: int, length: int, episode_return: float) -> None:
        self._writer.writerow([step, length, episode_return])
        self._file.flush()

    def close(self) -> None:
        self._file.close()


class SpecLog:
    """``stl.csv`` of every run of a batch: one row per window of training.

    A row has ``step`` (the agent's env steps at the window's end) and
    :meth:`~stlreward.shaping.RewardStatistics.summary` over that agent's sub-environments:
    the rewards delivered to its learner in the window (``rewards``, ``reward_mean``,
    ``reward_min``, ``reward_max``), its training episodes that ended in the window judged by
    the spec under classical semantics (``episodes``, ``satisfied``, ``robustness_mean``) and the
    share of their steps at which each top-level conjunct was the least
    (``binding/<conjunct>``). A key with no data in the window (no episode ended) is empty.
    The same numbers go to each run's TensorBoard under ``stl/``.

    Args:
        statistics: fed by the batch's recorder; reset at every :meth:`record`.
        folders: one run folder per agent, in the batch's order.
        envs_per_agent: agent k owns sub-environments ``k · envs_per_agent`` onwards.
        boards: TensorBoard writers, one per agent (optional).
    """

    def __init__(
        self,
        statistics: RewardStatistics,
        folders: Sequence[Path],
        envs_per_agent: int = 1,
        boards: Sequence[Any] | None = None,
    ) -> None:
        self.statistics, self.folders, self.boards = statistics, list(folders), boards
        self.envs_per_agent = envs_per_agent
        self.rows: list[list[dict[str, float]]] = [[] for _ in self.folders]

    def record(self, step: int) -> None:
        """Close the window at ``step``: one row per agent, written at once; start the next."""
        n = self.envs_per_agent
        for k, folder in enumerate(self.folders):
            window = self.statistics.summary(envs=np.arange(k * n, (k + 1) * n))
            self.rows[k].append({"step": float(step), **window})
            write_rows(folder / SPEC_LOG, self.rows[k])
            if self.boards is not None:
                for key, value in window.items():
                    self.boards[k].add_scalar(f"stl/{key}", value, step)
        self.statistics.reset()

    @staticmethod
    def write_records(folder: Path, records: Sequence[tuple[int, Mapping[str, float]]]) -> None:
        """``stl.csv`` from ``(num_timesteps, summary)`` windows, as
        :class:`~stlreward.integrations.sb3.STLLoggerCallback` keeps them (the SB3 paths)."""
        write_rows(folder / SPEC_LOG, [{"step": step, **window} for step, window in records])
