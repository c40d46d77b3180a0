"""Each arm's evaluation metrics at each evaluation step, mean [95 % CI] over seeds.

Reads the ``eval.csv`` of every run in a quadrotor experiment folder, finished or still
running (the table of ``docs/results/quadrotor-history.md``'s long comparison); with ``--against``,
each arm and step against another folder's same arm and step (Mann–Whitney U, two-sided; the
seeds as samples). ``FOLDER:ARM`` names one arm; with an arm named on both sides, that arm is
compared with the other, whatever their names, and ``--common-seeds`` keeps the seeds that both
ran (e.g. BHNR of the reach conjunct alone against vanilla on the same seeds)::

    python docs/results/quadrotor-ablation/by_step.py runs/quadrotor-memory --every 1000000
    python docs/results/quadrotor-ablation/by_step.py runs/quadrotor-v6 \
        --against runs/quadrotor-memory
    python docs/results/quadrotor-ablation/by_step.py runs/quadrotor-v15-reach:bhnr \
        --against runs/quadrotor-v15:vanilla --common-seeds --every 1000000
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="FOLDER, or FOLDER:ARM for one arm")
    parser.add_argument("--every", type=int, default=500_000, help="show every n-th env step")
    parser.add_argument("--against", help="compare with this FOLDER's (or FOLDER:ARM's) runs")
    parser.add_argument("--common-seeds", action="store_true", help="only the seeds both sides ran")
    args = parser.parse_args()
    steps = read(args.folder, args.every)
    other = read(args.against, args.every) if args.against else {}
    if ":" in args.folder and args.against and ":" in args.against:
        other = {arm: other.get(args.against.partition(":")[2], {}) for arm in steps}
    header = [f"{key}, this / other (p)" if other else key for key in METRICS]
    print("| arm | env steps | seeds | " + " | ".join(header) + " |")
    print("|---" * (3 + len(METRICS)) + "|")
    for arm, by_step in steps.items():
        for step, this in sorted(by_step.items()):
            that = other.get(arm, {}).get(step, {})
            if args.common_seeds:
                this = {seed: row for seed, row in this.items() if seed in that}
                that = {seed: row for seed, row in that.items() if seed in this}
            if other and not that or not this:
                continue
            table = np.array(list(this.values()))
            theirs = np.array(list(that.values()))
            cells = []
            for column, factor in enumerate(METRICS.values()):
                digits = 3 if factor == 1.0 else 1
                if other:
                    a, b = table[:, column], theirs[:, column]
                    p = (
                        1.0
                        if np.all(a == a[0]) and np.all(b == a[0])
                        else mannwhitneyu(a, b).pvalue
                    )
                    cells.append(
                        f"{factor * a.mean():.{digits}f} / {factor * b.mean():.{digits}f} ({p:.2f})"
                    )
                    continue
                mean, low, high = (factor * x for x in mean_ci(table[:, column]))
                cells.append(f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]")
            seeds = f"{len(this)} / {len(that)}" if other else str(len(this))
            print(f"| {arm} | {step / 1e6:g} M | {seeds} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
