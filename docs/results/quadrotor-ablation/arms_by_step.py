"""Arms of different experiment folders on the same seeds, step by step.

``by_step.py --against`` compares one arm with the same arm of another folder; this compares
named arms across folders (e.g. BHNR of the reach conjunct alone against vanilla), on the seeds
they share, at every ``--every`` env steps: mean over those seeds of each metric of the
policies as trained (``eval.csv``), with the Mann–Whitney p of each arm against the first::

    python docs/results/quadrotor-ablation/arms_by_step.py runs/quadrotor-v15:vanilla \
        runs/quadrotor-v15-reach:bhnr runs/quadrotor-v15-scaled:bhnr_scaled --every 1000000
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import mannwhitneyu

METRICS = {"final_distance": 1.0, "success": 100.0, "hold": 100.0, "crash": 100.0}


def curves(folder: Path, arm: str) -> dict[int, pd.DataFrame]:
    """Each seed's eval.csv of ``arm`` under ``folder``."""
    found = {}
    for path in sorted(folder.glob(f"{arm}__seed*/eval.csv")):
        found[int(path.parent.name.rsplit("seed", 1)[1])] = pd.read_csv(path)
    return found


def at_step(curve: pd.DataFrame, step: int) -> pd.Series | None:
    """The last evaluation at or before ``step`` (within one evaluation interval)."""
    before = curve[curve["step"] <= step + 1000]
    return None if before.empty or before["step"].iloc[-1] < step - 250_000 else before.iloc[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("arms", nargs="+", help="FOLDER:ARM, the first is the reference")
    parser.add_argument("--every", type=int, default=1_000_000)
    args = parser.parse_args()
    runs = {}
    for item in args.arms:
        folder, arm = item.rsplit(":", 1)
        runs[item] = curves(Path(folder), arm)
    seeds = sorted(set.intersection(*(set(found) for found in runs.values())))
    last = min(int(curve["step"].max()) for found in runs.values() for curve in found.values())
    print(f"seeds {seeds[0]}-{seeds[-1]} ({len(seeds)})")
    print("| arm | env steps | " + " | ".join(f"{name} (p)" for name in METRICS) + " |")
    print("|---|---|" + "---|" * len(METRICS))
    reference = args.arms[0]
    for step in range(args.every, last + 1, args.every):
        table = {}
        for item, found in runs.items():
            rows = [at_step(found[seed], step) for seed in seeds]
            if any(row is None for row in rows):
                break
            table[item] = {
                name: np.array([row[name] * f for row in rows]) for name, f in METRICS.items()
            }
        for item, values in table.items():
            cells = []
            for name in METRICS:
                cell = (
                    f"{values[name].mean():.3f}"
                    if name == "final_distance"
                    else f"{values[name].mean():.1f}"
                )
                if item != reference and reference in table:
                    other = table[reference][name]
                    same = np.all(values[name] == other)
                    cell += (
                        " (1.00)" if same else f" ({mannwhitneyu(values[name], other).pvalue:.2f})"
                    )
                cells.append(cell)
            print(f"| {item} | {step / 1e6:g} M | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
