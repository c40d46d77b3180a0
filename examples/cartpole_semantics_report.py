"""The cart-pole semantics axis as one table (docs/results/cartpole.md, semantics section).

The BHNR arm under each semantics (examples/configs/cartpole_semantics/*.toml, one folder each)
against its filtering twin and the vanilla arm of the 100k study (the same seeds, taken from
that study's folder), all at 100k env steps with Table I's Double DQN::

    python examples/cartpole_semantics_report.py runs/cartpole-final runs/cartpole-semantics \\
        --figure docs/results/cartpole-semantics.png

Prints a Markdown table: per semantics, seeds solved, median steps to solve, AUC of the
evaluation length (mean [95 % bootstrap CI]), the final evaluation length and drift, and
two-sided tests against filtering (log-rank on steps to solve, Mann-Whitney U on the AUC).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from stlreward.experiments.efficiency import compare, efficiency, plot_share_solved
from stlreward.experiments.report import load_runs
from stlreward.experiments.stats import mean_ci

SEMANTICS = ("classical", "smooth", "agm", "cumulative")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", type=Path, help="the 100k study's folder (vanilla, bhnr arms)")
    parser.add_argument("semantics", type=Path, help="folder with one subfolder per semantics")
    parser.add_argument("--figure", type=Path, help="also draw the share of seeds solved here")
    args = parser.parse_args()
    arms: dict[str, list] = {}
    seeds: set[int] = set()
    for name in SEMANTICS:
        runs = load_runs(args.semantics / name).get("bhnr", [])
        if runs:
            arms[f"bhnr, {name}"] = runs
            seeds |= {int(record["spec"]["seed"]) for _, record in runs}
    study = load_runs(args.study)
    for arm, label in (("bhnr", "bhnr, filtering (the paper's)"), ("vanilla", "vanilla")):
        arms = {label: [r for r in study[arm] if int(r[1]["spec"]["seed"]) in seeds], **arms}
    results = efficiency(arms, "length", 475.0, 2)
    reference = next(r for r in results if r.arm.startswith("bhnr, filtering"))
    if args.figure:
        colours = dict(zip(arms, ("C0", "C3", "C1", "C2", "C4", "C5"), strict=False))
        title = "Cart-pole, BHNR under each semantics: share of seeds solved"
        plot_share_solved(args.figure, results, colours, title)
    print(
        "| arm | seeds | solved | median steps to solve | AUC (episode length) | final length "
        "| drift abs(x), m | log-rank p vs filtering | AUC Mann-Whitney p vs filtering |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for result in results:
        runs = arms[result.arm]
        solved = [s for s in result.solved if s is not None]
        median = f"{np.median(solved):.0f}" if solved else "–"
        cells = []
        for values in (
            result.auc,
            [r["result"]["length"] for _, r in runs],
            [r["result"]["drift_x"] for _, r in runs],
        ):
            mean, low, high = mean_ci(values)
            cells.append(
                f"{mean:.2f} [{low:.2f}, {high:.2f}]"
                if max(values) < 10
                else f"{mean:.1f} [{low:.1f}, {high:.1f}]"
            )
        tests = compare(result, reference) if result is not reference else None
        p = f"{tests['logrank_p']:.3g} | {tests['auc_mannwhitney_p']:.3g}" if tests else "– | –"
        print(
            f"| {result.arm} | {len(result.seeds)} | {len(solved)}/{len(result.seeds)} | "
            f"{median} | {cells[0]} | {cells[1]} | {cells[2]} | {p} |"
        )


if __name__ == "__main__":
    main()
