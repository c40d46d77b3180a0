"""Turn finished runs into the case studies' figure and table, with 95 % confidence intervals.

Reads only what runs leave in their folders (``result.json``, ``episodes.csv``, ``eval.csv``), so
a report can be redrawn at any time from any set of finished runs.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from stlreward.experiments.runner import RESULT_FILE, load_record
from stlreward.experiments.stats import band, mean_ci, moving_average, step_curve

__all__ = ["Metric", "load_runs", "write_report"]

ARM_COLOURS = {
    "vanilla": "tab:blue",
    "bhnr": "tab:red",
    "tltl": "tab:green",
    "past_window": "tab:purple",
}


class Metric:
    """A column of the results table: a key of the runs' results, its label and format."""

    def __init__(self, key: str, label: str, fmt: str = "{:.1f}", scale: float = 1.0) -> None:
        self.key, self.label, self.fmt, self.scale = key, label, fmt, scale


def load_runs(
    root: Path, order: Sequence[str] = ()
) -> dict[str, list[tuple[Path, dict[str, Any]]]]:
    """Finished runs under ``root``, grouped by arm (arms in ``order`` first), sorted by seed."""
    arms: dict[str, list[tuple[Path, dict[str, Any]]]] = {}
    for result in sorted(root.glob(f"*/{RESULT_FILE}")):
        record = load_record(result.parent)
        if record is not None:
            arms.setdefault(record["spec"]["arm"], []).append((result.parent, record))
    for runs in arms.values():
        runs.sort(key=lambda run: run[1]["spec"]["seed"])
    rank = {arm: i for i, arm in enumerate(order)}
    return dict(sorted(arms.items(), key=lambda item: (rank.get(item[0], len(rank)), item[0])))


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        return {}
    return {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}


def _training_curves(
    runs: Sequence[tuple[Path, Mapping[str, Any]]], grid: np.ndarray, smooth: int
) -> np.ndarray:
    curves = []
    for folder, _ in runs:
        log = _read_csv(folder / "episodes.csv")
        if not log:
            curves.append(np.full(grid.shape, np.nan))
            continue
        curves.append(step_curve(log["step"], moving_average(log["length"], smooth), grid))
    return np.array(curves)


def _eval_curves(
    runs: Sequence[tuple[Path, Mapping[str, Any]]], key: str
) -> tuple[np.ndarray, np.ndarray]:
    logs = [_read_csv(folder / "eval.csv") for folder, _ in runs]
    steps = logs[0]["step"]
    if any(len(log["step"]) != len(steps) for log in logs):
        raise ValueError("runs of one arm have different evaluation schedules")
    return steps, np.array([log[key] for log in logs])


def _format_ci(values: Sequence[float], metric: Metric) -> str:
    mean, low, high = mean_ci([v * metric.scale for v in values])
    if math.isnan(mean):
        return "–"
    if math.isnan(low):
        return metric.fmt.format(mean)
    return f"{metric.fmt.format(mean)} [{metric.fmt.format(low)}, {metric.fmt.format(high)}]"


def results_table(
    arms: Mapping[str, Sequence[tuple[Path, Mapping[str, Any]]]], metrics: Sequence[Metric]
) -> str:
    """A Markdown table: one row per arm, mean [95 % CI] over seeds for each metric."""
    lines = [
        "| arm | seeds | " + " | ".join(m.label for m in metrics) + " |",
        "|---|---|" + "---|" * len(metrics),
    ]
    for arm, runs in arms.items():
        cells = []
        for metric in metrics:
            values = [run[1]["result"].get(metric.key) for run in runs]
            present = [float(v) for v in values if v is not None]
            cell = _format_ci(present, metric)
            if len(present) < len(values):
                cell += f" ({len(present)}/{len(values)})"
            cells.append(cell)
        lines.append(f"| {arm} | {len(runs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_learning(
    path: Path,
    arms: Mapping[str, Sequence[tuple[Path, Mapping[str, Any]]]],
    steps: int,
    panels: Sequence[tuple[str, str]],
    title: str,
    smooth: int = 10,
) -> Path:
    """Training episode length against env steps, then one panel per evaluation metric.

    Each curve is the mean over seeds with its 95 % confidence band.

    Args:
        panels: (key in eval.csv, axis label) for the panels after the first.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(0, steps, 101)[1:]
    fig, axes = plt.subplots(1, 1 + len(panels), figsize=(5.2 * (1 + len(panels)), 3.8))
    for arm, runs in arms.items():
        colour = ARM_COLOURS.get(arm)
        label = f"{arm} ({len(runs)} seeds)"
        mean, low, high = band(_training_curves(runs, grid, smooth))
        axes[0].plot(grid, mean, color=colour, label=label)
        axes[0].fill_between(grid, low, high, color=colour, alpha=0.2, linewidth=0)
        for axis, (key, _) in zip(axes[1:], panels, strict=True):
            at, curves = _eval_curves(runs, key)
            mean, low, high = band(curves)
            axis.plot(at, mean, marker="o", markersize=3, color=colour, label=label)
            axis.fill_between(at, low, high, color=colour, alpha=0.2, linewidth=0)
    axes[0].set_ylabel(f"training episode length ({smooth}-episode mean)")
    for axis, (_, label) in zip(axes[1:], panels, strict=True):
        axis.set_ylabel(label)
    for axis in axes:
        axis.set_xlabel("environment steps")
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize="small")
    fig.suptitle(title, fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(
    root: Path,
    metrics: Sequence[Metric],
    panels: Sequence[tuple[str, str]],
    steps: int,
    title: str,
    figure_name: str,
    order: Sequence[str] = (),
) -> tuple[Path, str]:
    """Draw the figure and build the table from the finished runs under ``root``.

    Returns:
        The figure's path and the Markdown table.
    """
    arms = load_runs(root, order)
    if not arms:
        raise FileNotFoundError(f"no finished runs under {root}")
    figure = plot_learning(root / figure_name, arms, steps, panels, title)
    return figure, results_table(arms, metrics)
