"""Each arm's evaluation metrics at each evaluation step, mean [95 % CI] over seeds.

Reads the ``eval.csv`` of every run in an experiment folder, finished or still running; with
``against``, each arm and step against another folder's same arm and step (Mann–Whitney U,
two-sided; the seeds as samples). ``FOLDER:ARM`` names one arm; with an arm named on both
sides, that arm is compared with the other, whatever their names, and ``common_seeds`` keeps
the seeds that both ran (e.g. BHNR of the reach conjunct alone against vanilla on the same
seeds)::

    python -m research by-step runs/quadrotor-design --every 1000000
    python -m research by-step runs/quadrotor-reach:bhnr \
        --against runs/quadrotor-design:vanilla --common-seeds --every 1000000
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu  # type: ignore[import-untyped]

from stlreward.experiments.stats import mean_ci

METRICS = {"final_distance": 1.0, "success": 100.0, "hold": 100.0, "crash": 100.0}
"""The columns and the factor each is shown with (shares as %)."""

Table = dict[str, dict[int, dict[int, list[float]]]]
"""arm -> env step -> seed -> its row of METRICS."""


def read(source: str, every: int) -> Table:
    """The evaluations near a multiple of ``every`` of every run under ``FOLDER``, or of one
    arm's runs with ``FOLDER:ARM``."""
    folder, _, only = source.partition(":")
    steps: Table = {}
    for log in sorted(Path(folder).glob(f"{only or '*'}__seed*/eval.csv")):
        arm, _, seed = log.parent.name.partition("__seed")
        with open(log) as handle:
            for row in csv.DictReader(handle):
                # evaluations fall at the first step at or past each multiple of their period,
                # within one rollout of it; keep those near a multiple of every
                at = float(row["step"])
                step = round(at / every) * every
                if step == 0 or abs(at - step) > 0.05 * every:
                    continue
                values = [float(row[key]) for key in METRICS]
                steps.setdefault(arm, {}).setdefault(step, {})[int(seed)] = values
    return steps


def table(
    source: str, every: int = 500_000, against: str | None = None, common_seeds: bool = False
) -> list[str]:
    """The Markdown table of ``source``'s runs by step, alone or against ``against``'s."""
    steps = read(source, every)
    other = read(against, every) if against else {}
    if ":" in source and against and ":" in against:
        other = {arm: other.get(against.partition(":")[2], {}) for arm in steps}
    header = [f"{key}, this / other (p)" if other else key for key in METRICS]
    lines = ["| arm | env steps | seeds | " + " | ".join(header) + " |"]
    lines.append("|---" * (3 + len(METRICS)) + "|")
    for arm, by_step in steps.items():
        for step, this in sorted(by_step.items()):
            that = other.get(arm, {}).get(step, {})
            if common_seeds:
                this = {seed: row for seed, row in this.items() if seed in that}
                that = {seed: row for seed, row in that.items() if seed in this}
            if other and not that or not this:
                continue
            ours, theirs = np.array(list(this.values())), np.array(list(that.values()))
            cells = [
                _cell(ours[:, column], theirs[:, column] if other else None, factor)
                for column, factor in enumerate(METRICS.values())
            ]
            seeds = f"{len(this)} / {len(that)}" if other else str(len(this))
            lines.append(f"| {arm} | {step / 1e6:g} M | {seeds} | " + " | ".join(cells) + " |")
    return lines


def _cell(ours: np.ndarray, theirs: np.ndarray | None, factor: float) -> str:
    digits = 3 if factor == 1.0 else 1
    if theirs is None:
        mean, low, high = (factor * x for x in mean_ci(ours))
        return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"
    # Mann-Whitney is undefined where every value on both sides is the same
    same = bool(np.all(ours == ours[0]) and np.all(theirs == ours[0]))
    p = 1.0 if same else float(mannwhitneyu(ours, theirs).pvalue)
    return f"{factor * ours.mean():.{digits}f} / {factor * theirs.mean():.{digits}f} ({p:.2f})"
