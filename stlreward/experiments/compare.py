r"""Do two experiment folders agree? Per arm and metric, a two-sample test over seeds.

Used to check that two implementations of one study (the vectorised learners against the
Stable-Baselines3 path) give statistically indistinguishable results: for every arm present in
both folders and every metric, the means over seeds and the two-sided p-values of Welch's t-test
and of the Mann–Whitney U test (SciPy). Runs are matched by arm only: seeds are independent
samples of each implementation, not paired (the two paths draw different random numbers).

    python -m stlreward.experiments.compare runs/cartpole-vec50k runs/cartpole-sb3 \
        --metrics length,drift_x
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from stlreward.experiments.report import load_runs

__all__ = ["compare_folders"]


def compare_folders(first: Path, second: Path, metrics: Sequence[str]) -> str:
    """A Markdown table comparing the final results of the arms common to both folders."""
    from scipy import stats  # type: ignore[import-untyped]

    a, b = load_runs(first), load_runs(second)
    lines = [
        f"| arm | metric | {first.name}: seeds, mean | {second.name}: seeds, mean | "
        "Welch t p | Mann–Whitney p |",
        "|---|---|---|---|---|---|",
    ]
    for arm in [arm for arm in a if arm in b]:
        for metric in metrics:
            x = np.array([run[1]["result"][metric] for run in a[arm]], dtype=float)
            y = np.array([run[1]["result"][metric] for run in b[arm]], dtype=float)
            welch = stats.ttest_ind(x, y, equal_var=False).pvalue
            mann_whitney = stats.mannwhitneyu(x, y).pvalue
            lines.append(
                f"| {arm} | {metric} | {len(x)}, {x.mean():.3f} | {len(y)}, {y.mean():.3f} | "
                f"{welch:.3f} | {mann_whitney:.3f} |"
            )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("first", type=Path)
    parser.add_argument("second", type=Path)
    parser.add_argument("--metrics", default="length,drift_x", help="comma-separated")
    args = parser.parse_args(argv)
    print(compare_folders(args.first, args.second, args.metrics.split(",")))


if __name__ == "__main__":
    main()
