"""Each arm's evaluation metrics at each evaluation step, mean [95 % CI] over seeds.

Reads the ``eval.csv`` of every run in a quadrotor experiment folder, finished or still
running (the table of ``docs/results/quadrotor.md``'s long comparison)::

    python docs/results/quadrotor-ablation/by_step.py runs/quadrotor-memory --every 1000000
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from stlreward.experiments.stats import mean_ci

METRICS = {"final_distance": 1.0, "success": 100.0, "hold": 100.0, "crash": 100.0}
"""The columns and the factor each is shown with (shares as %)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--every", type=int, default=500_000, help="show every n-th env step")
    args = parser.parse_args()
    steps: dict[str, dict[int, list[list[float]]]] = {}
    for log in sorted(args.folder.glob("*__seed*/eval.csv")):
        arm = log.parent.name.split("__")[0]
        with open(log) as handle:
            for row in csv.DictReader(handle):
                # evaluations fall at the first step at or past each multiple of their period,
                # within one rollout of it; keep those near a multiple of --every
                at = float(row["step"])
                step = round(at / args.every) * args.every
                if abs(at - step) > 0.05 * args.every:
                    continue
                values = [float(row[key]) for key in METRICS]
                steps.setdefault(arm, {}).setdefault(step, []).append(values)
    print("| arm | env steps | seeds | " + " | ".join(METRICS) + " |")
    print("|---" * (3 + len(METRICS)) + "|")
    for arm, by_step in steps.items():
        for step, rows in sorted(by_step.items()):
            if step == 0 or step % args.every:
                continue
            table = np.array(rows)
            cells = []
            for column, factor in enumerate(METRICS.values()):
                mean, low, high = (factor * x for x in mean_ci(table[:, column]))
                digits = 3 if factor == 1.0 else 1
                cells.append(f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]")
            print(f"| {arm} | {step / 1e6:g} M | {len(rows)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
