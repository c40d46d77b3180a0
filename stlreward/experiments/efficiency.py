"""Sample efficiency across seeds: when does each run learn, and how do arms compare?

The paper's claim for cart-pole is that the STL-shaped agent "learns sooner". Read per seed from
each run's ``eval.csv`` (evaluations on fixed held-out episodes):

* **steps to first success**: the first evaluation whose metric reaches the threshold;
* **steps to solve**: the first of ``consecutive`` evaluations in a row that do (one good
  evaluation can be luck);
* **share solved against env steps**: per arm, the fraction of seeds solved by each step; a run
  that never solves counts as unsolved throughout (censored at its budget, not dropped);
* **area under the evaluation curve** (AUC): the trapezoid area of the metric against env steps,
  divided by the span of steps, so it is the curve's average level (in the metric's units) and
  rewards learning early as well as learning well.

Tests of a difference between an arm and the reference arm: the log-rank test on steps to solve
(a survival test that handles runs that never solved as censored at their budget), and the
Mann–Whitney U test on the AUC (no normality assumed; seeds are independent samples), both
two-sided, from SciPy.

Example:
    >>> import numpy as np
    >>> from stlreward.experiments.efficiency import first_step, auc
    >>> steps, values = np.array([0, 10, 20, 30]), np.array([10, 480, 300, 490])
    >>> first_step(steps, values, 475, 1), first_step(steps, values, 475, 2)
    (10.0, None)
    >>> float(auc(steps, values))
    343.3333333333333
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from stlreward.experiments.plotting import pyplot
from stlreward.experiments.report import read_csv
from stlreward.experiments.stats import mean_ci

__all__ = [
    "ArmEfficiency",
    "auc",
    "compare",
    "efficiency",
    "efficiency_table",
    "first_step",
    "plot_share_solved",
]


def first_step(
    steps: NDArray[Any], values: NDArray[Any], threshold: float, consecutive: int
) -> float | None:
    """The step of the first of ``consecutive`` evaluations in a row with value >= threshold."""
    streak = 0
    for index, value in enumerate(values):
        streak = streak + 1 if value >= threshold else 0
        if streak == consecutive:
            return float(steps[index - streak + 1])
    return None


def auc(steps: NDArray[Any], values: NDArray[Any]) -> float:
    """The area under ``values`` against ``steps`` over the span of steps: the mean level."""
    span = float(steps[-1] - steps[0])
    if span <= 0:
        return float(values[-1])
    return float(np.trapezoid(values, steps) / span)


@dataclass(frozen=True)
class ArmEfficiency:
    """One arm's runs: per seed, steps to first success and to solve (None: never), and AUC."""

    arm: str
    seeds: tuple[int, ...]
    first: tuple[float | None, ...]
    solved: tuple[float | None, ...]
    auc: tuple[float, ...]
    budget: float

    def share_solved(self, grid: NDArray[Any]) -> NDArray[np.float64]:
        """The fraction of seeds solved at or before each step of ``grid``."""
        at = np.array([math.inf if s is None else s for s in self.solved])
        share: NDArray[np.float64] = (at[None, :] <= grid[:, None]).mean(axis=1)
        return share


def _read_eval(folder: Path, key: str) -> tuple[NDArray[Any], NDArray[Any]]:
    log = read_csv(folder / "eval.csv")
    return log["step"], log[key]


def efficiency(
    arms: Mapping[str, Sequence[tuple[Path, Mapping[str, Any]]]],
    key: str,
    threshold: float,
    consecutive: int,
) -> list[ArmEfficiency]:
    """Per arm, the sample-efficiency measures of its runs' ``eval.csv`` column ``key``."""
    out = []
    for arm, runs in arms.items():
        curves = [_read_eval(folder, key) for folder, _ in runs]
        out.append(
            ArmEfficiency(
                arm,
                tuple(int(record["spec"]["seed"]) for _, record in runs),
                tuple(first_step(s, v, threshold, 1) for s, v in curves),
                tuple(first_step(s, v, threshold, consecutive) for s, v in curves),
                tuple(auc(s, v) for s, v in curves),
                float(max(s[-1] for s, _ in curves)),
            )
        )
    return out


def compare(arm: ArmEfficiency, reference: ArmEfficiency) -> dict[str, float]:
    """Two-sided p-values of ``arm`` against ``reference``: log-rank on steps to solve
    (never-solved runs censored at their budget), Mann–Whitney U on the AUC."""
    from scipy import stats  # type: ignore[import-untyped]

    def censored(effort: ArmEfficiency) -> Any:
        solved = [s for s in effort.solved if s is not None]
        never = [effort.budget] * (len(effort.solved) - len(solved))
        return stats.CensoredData(uncensored=solved, right=never)

    if any(s is not None for s in arm.solved + reference.solved):
        logrank = float(stats.logrank(censored(arm), censored(reference)).pvalue)
    else:
        logrank = math.nan  # no run of either arm solved: no event to compare
    mann_whitney = float(stats.mannwhitneyu(arm.auc, reference.auc).pvalue)
    return {"logrank_p": logrank, "auc_mannwhitney_p": mann_whitney}


def efficiency_table(results: Sequence[ArmEfficiency], reference: str, unit: str) -> str:
    """A Markdown table: per arm, seeds solved, median steps to first success and to solve
    (over the runs that did), AUC mean [95 % CI], and the tests against ``reference``."""
    base = next((r for r in results if r.arm == reference), None)
    lines = [
        f"| arm | seeds | solved | median steps to first success | median steps to solve | "
        f"AUC ({unit}) | log-rank p vs {reference} | AUC Mann–Whitney p vs {reference} |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for result in results:
        solved = [s for s in result.solved if s is not None]
        first = [s for s in result.first if s is not None]
        mean, low, high = mean_ci(result.auc)
        tests = compare(result, base) if base is not None and result is not base else {}
        lines.append(
            f"| {result.arm} | {len(result.seeds)} | {len(solved)}/{len(result.seeds)} | "
            f"{_median(first)} | {_median(solved)} | {mean:.1f} [{low:.1f}, {high:.1f}] | "
            f"{_p(tests.get('logrank_p'))} | {_p(tests.get('auc_mannwhitney_p'))} |"
        )
    return "\n".join(lines)


def _median(values: Sequence[float]) -> str:
    return f"{np.median(values):.0f}" if values else "–"


def _p(value: float | None) -> str:
    if value is None:
        return "–"
    return "n/a (no run solved)" if math.isnan(value) else f"{value:.3g}"


def plot_share_solved(
    path: Path, results: Sequence[ArmEfficiency], colours: Mapping[str, str], title: str
) -> Path:
    """The share of seeds solved against env steps, one step curve per arm."""
    plt = pyplot()

    budget = max(r.budget for r in results)
    grid = np.linspace(0, budget, 401)
    fig, axis = plt.subplots(figsize=(6.4, 4.0))
    for result in results:
        label = f"{result.arm} ({len(result.seeds)} seeds)"
        share = 100 * result.share_solved(grid)
        axis.step(grid, share, where="post", color=colours.get(result.arm), label=label)
    axis.set_xlabel("environment steps")
    axis.set_ylabel("seeds solved, % (never solved = unsolved)")
    axis.set_ylim(-2, 102)
    axis.grid(alpha=0.3)
    axis.legend(fontsize="small")
    axis.set_title(title, fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
