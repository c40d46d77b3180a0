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

from stlreward.experiments.plotting import pyplot
from stlreward.experiments.records import RESULT_FILE, ExperimentError, NoRunsError, load_record
from stlreward.experiments.stats import MIN_SEEDS, band, mean_ci, moving_average, step_curve

__all__ = [
    "EPISODE_LENGTH",
    "Metric",
    "TrainingCurve",
    "load_runs",
    "read_csv",
    "plot_trajectories",
    "small_run_warning",
    "spec_section",
    "write_report",
]

ARM_COLOURS = {
    "vanilla": "tab:blue",
    "bhnr": "tab:red",
    "tltl": "tab:green",
    "past_window": "tab:purple",
    "bhnr_normalized": "tab:orange",
    "bhnr_scaled": "tab:brown",
}


class Metric:
    """A column of the results table: a key of the runs' results, its label and format."""

    def __init__(self, key: str, label: str, fmt: str = "{:.1f}", scale: float = 1.0) -> None:
        self.key, self.label, self.fmt, self.scale = key, label, fmt, scale


class TrainingCurve:
    """The first panel of the learning figure: a column of each run's training log.

    Args:
        key: the column to plot against the log's ``step`` column.
        label: the y-axis label (the smoothing is appended).
        log: the CSV file in each run's folder.
        unit: what a row of the log is ("episode", "rollout"), for the smoothing label.
        normalise: map each arm's curves to [0, 1] by the minimum and maximum of that arm's
            smoothed curves over all its runs. Arms whose rewards have different scales then
            share one axis (the paper's Remark on Fig. 3); the spread between seeds is kept,
            but levels are no longer comparable between arms, only shapes.
    """

    def __init__(
        self,
        key: str,
        label: str,
        log: str = "episodes.csv",
        unit: str = "episode",
        normalise: bool = False,
    ) -> None:
        self.key, self.label, self.log, self.unit = key, label, log, unit
        self.normalise = normalise


EPISODE_LENGTH = TrainingCurve("length", "training episode length")
"""The default first panel: the length of training episodes (the cart-pole figure)."""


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


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A CSV log with a header as one float array per column ({} if it has no rows).

    Raises:
        ExperimentError: a row is cut short, too long, or holds a cell that is not a number
            (a truncated or edited log), naming the file and the row.
    """
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except (UnicodeDecodeError, csv.Error) as error:
        raise ExperimentError(f"{path} is not a CSV log ({error})") from None
    if not rows:
        return {}
    columns: dict[str, list[float]] = {key: [] for key in rows[0]}
    for number, row in enumerate(rows, 2):  # the header is line 1
        if None in row or None in row.values():
            raise ExperimentError(
                f"{path}: line {number} has {'more' if None in row else 'fewer'} cells than "
                "the header (a truncated or edited log)"
            )
        for key, cell in row.items():
            # an empty cell is a value the row did not have (SpecLog's windows without episodes)
            try:
                columns[key].append(float(cell) if cell else math.nan)
            except ValueError:
                raise ExperimentError(
                    f"{path}: line {number}, column {key!r} holds {cell!r}, not a number"
                ) from None
    return {key: np.array(values) for key, values in columns.items()}


def _training_curves(
    runs: Sequence[tuple[Path, Mapping[str, Any]]],
    grid: np.ndarray,
    smooth: int,
    curve: TrainingCurve,
) -> np.ndarray:
    curves = []
    for folder, _ in runs:
        log = read_csv(folder / curve.log)
        if not log:
            curves.append(np.full(grid.shape, np.nan))
            continue
        curves.append(step_curve(log["step"], moving_average(log[curve.key], smooth), grid))
    values = np.array(curves)
    if curve.normalise:
        values = _min_max(values)
    return values


def _min_max(values: np.ndarray) -> np.ndarray:
    """``values`` mapped to [0, 1] by their own finite minimum and maximum (0 where constant)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return values
    low, high = finite.min(), finite.max()
    return (values - low) / (high - low) if high > low else np.where(np.isnan(values), np.nan, 0.0)


def _eval_curves(
    runs: Sequence[tuple[Path, Mapping[str, Any]]], key: str
) -> tuple[np.ndarray, np.ndarray]:
    logs = [read_csv(folder / "eval.csv") for folder, _ in runs]
    for (folder, _), log in zip(runs, logs, strict=True):
        missing = [column for column in ("step", key) if column not in log]
        if missing:
            raise ExperimentError(
                f"{folder / 'eval.csv'} has no column {missing[0]!r} (no evaluation yet, or "
                "a truncated log)"
            )
    steps = logs[0]["step"]
    if any(len(log["step"]) != len(steps) for log in logs):
        raise ExperimentError("runs of one arm have different evaluation schedules")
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
    """A Markdown table: one row per arm, mean [95 % bootstrap CI] over seeds for each metric."""
    lines = [
        "| arm | seeds | " + " | ".join(m.label for m in metrics) + " |",
        "|---|---|" + "---|" * len(metrics),
    ]
    for arm, runs in arms.items():
        cells = []
        for metric in metrics:
            values = _metric_values(runs, metric.key)
            present = [float(v) for v in values if v is not None]
            cell = _format_ci(present, metric)
            if len(present) < len(values):
                cell += f" ({len(present)}/{len(values)})"
            cells.append(cell)
        lines.append(f"| {arm} | {len(runs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _metric_values(runs: Sequence[tuple[Path, Mapping[str, Any]]], key: str) -> list[float | None]:
    """Each run's metric ``key``: a number, or None where the run recorded it as undefined
    (null, e.g. steps to solve of a run that never solved). An arm whose runs all lack the
    metric does not report it (a reference controller does not train): all None.

    Raises:
        ExperimentError: some runs of the arm have the metric and another lacks it (an edited
            or truncated record would otherwise make a silently smaller mean), or a value is
            not a number; the message names the file.
    """
    having = [key in record["result"] for _, record in runs]
    if not any(having):
        return [None] * len(runs)
    values: list[float | None] = []
    for (folder, record), has in zip(runs, having, strict=True):
        if not has:
            raise ExperimentError(
                f"{folder / RESULT_FILE} has no metric {key!r}, which the other runs of its arm "
                "have (an edited or partial record): rerun it, or remove its folder"
            )
        value = record["result"][key]
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise ExperimentError(
                f"{folder / RESULT_FILE}: metric {key!r} is {value!r}, not a number"
            )
        values.append(None if value is None else float(value))
    return values


SPEC_LOG = "stl.csv"
"""Each run's windows of what its learner was trained on (``experiments.logs.SpecLog``)."""


def spec_section(
    arms: Mapping[str, Sequence[tuple[Path, Mapping[str, Any]]]], share: float = 0.1
) -> str:
    """What the spec said during training, from each run's ``stl.csv``: a report section.

    A heading, a paragraph and a Markdown table of one row per arm and quantity: the binding
    share of each top-level conjunct of the spec the arm's episodes were judged by (the arm's
    own, scaled for ``bhnr_scaled``, or the case study's for ``vanilla``), the share of
    training episodes that satisfied it, and the mean reward delivered to the learner. Each
    cell is the mean [95 % CI] over seeds of a run's mean over the first (or last) ``share``
    of its windows. "" if no run has a log.
    """
    lines = []
    for arm, runs in arms.items():
        logs = [read_csv(folder / SPEC_LOG) for folder, _ in runs if (folder / SPEC_LOG).exists()]
        logs = [log for log in logs if log]
        if not logs:
            continue
        keys = [key for key in logs[0] if key.startswith("binding/")]
        for key in [*keys, "satisfied", "reward_mean"]:
            cells = []
            for part in ("first", "last"):
                values = [_tenth(log.get(key), share, part) for log in logs]
                cells.append(_format_ci(values, Metric(key, key, "{:.3g}")))
            what = {"satisfied": "episodes satisfied", "reward_mean": "reward delivered, mean"}
            label = f"binds: `{key[len('binding/') :]}`" if key in keys else what[key]
            lines.append(f"| {arm} | {len(logs)} | {label} | " + " | ".join(cells) + " |")
    if not lines:
        return ""
    header = [
        f"| arm | seeds | quantity | first {share:.0%} of training | last {share:.0%} |",
        "|---|---|---|---|---|",
    ]
    return (
        "\n## What the spec said during training\n\n"
        "From each run's `stl.csv` (one window per rollout or per fixed number of steps). "
        "*Binds*: the share of the training episodes' steps at which that top-level conjunct "
        "had the least classical robustness, so decided the spec's minimum (the spec of the "
        "arm's own reward, scaled for `bhnr_scaled`; the case study's spec for `vanilla`). "
        "*Episodes satisfied*: the share of training episodes with classical robustness > 0. "
        "*Reward delivered*: what the learner was trained on, after the terminal reward and "
        "any normalisation. Each cell: mean [95 % CI] over seeds of a run's mean over the first "
        f"or last {share:.0%} of its windows.\n\n" + "\n".join(header + lines) + "\n"
    )


def _tenth(values: np.ndarray | None, share: float, part: str) -> float:
    """The mean of the first or last ``share`` of a log's windows (NaN windows ignored)."""
    if values is None or not values.size:
        return math.nan
    count = max(1, round(share * values.size))
    chunk = values[:count] if part == "first" else values[-count:]
    chunk = chunk[~np.isnan(chunk)]
    return float(chunk.mean()) if chunk.size else math.nan


def plot_learning(
    path: Path,
    arms: Mapping[str, Sequence[tuple[Path, Mapping[str, Any]]]],
    steps: int,
    panels: Sequence[tuple[str, str]],
    title: str,
    smooth: int = 10,
    training: TrainingCurve = EPISODE_LENGTH,
) -> Path:
    """A training curve against env steps, then one panel per evaluation metric.

    Each curve is the mean over seeds with its 95 % bootstrap confidence band; an arm with
    fewer than :data:`~stlreward.experiments.stats.MIN_SEEDS` seeds is drawn as one thin line
    per seed instead (too few to estimate a band).

    Args:
        panels: (key in eval.csv, axis label) for the panels after the first.
        training: the first panel (default: training episode length).
    """
    plt = pyplot()

    grid = np.linspace(0, steps, 101)[1:]
    fig, axes = plt.subplots(1, 1 + len(panels), figsize=(5.2 * (1 + len(panels)), 3.8))
    for arm, runs in arms.items():
        colour = ARM_COLOURS.get(arm)
        label = f"{arm} ({len(runs)} seeds)"
        _draw(axes[0], grid, _training_curves(runs, grid, smooth, training), colour, label)
        for axis, (key, _) in zip(axes[1:], panels, strict=True):
            at, curves = _eval_curves(runs, key)
            _draw(axis, at, curves, colour, label, marker="o")
    axes[0].set_ylabel(f"{training.label} ({smooth}-{training.unit} mean)")
    for axis, (_, label) in zip(axes[1:], panels, strict=True):
        axis.set_ylabel(label)
    for axis in axes:
        axis.set_xlabel("environment steps")
        axis.grid(alpha=0.3)
        # A metric that is never negative (a rate, a distance) gets an axis that is not either:
        # autoscaling puts a constant 0 mid-axis, as if the band reached below it.
        bottom, top = axis.dataLim.intervaly
        if bottom >= 0:
            axis.set_ylim(0, top * 1.05 if top > 0 else 1)
    axes[0].legend(fontsize="small")
    fig.suptitle(title, fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _draw(
    axis: Any, at: np.ndarray, curves: np.ndarray, colour: str | None, label: str, marker: str = ""
) -> None:
    """Mean and band over seeds, or one line per seed below MIN_SEEDS seeds."""
    if len(curves) < MIN_SEEDS:
        for index, curve in enumerate(curves):
            seed_label = f"{label}, one line per seed" if index == 0 else None
            axis.plot(
                at, curve, marker=marker, markersize=2, lw=0.8, color=colour, label=seed_label
            )
        return
    mean, low, high = band(curves)
    axis.plot(at, mean, marker=marker, markersize=3, color=colour, label=label)
    axis.fill_between(at, low, high, color=colour, alpha=0.2, linewidth=0)


def small_run_warning(arms: Mapping[str, Sequence[Any]]) -> str:
    """A paragraph for reports whose arms have too few seeds to compare ("" if none has)."""
    fewest = min(len(runs) for runs in arms.values())
    if fewest >= MIN_SEEDS:
        return ""
    return (
        f"**Too small to compare arms**: {fewest} seed(s) per arm (fewer than {MIN_SEEDS}), so "
        "the figure shows one line per seed and the intervals below say little. This is a "
        "smoke run that shows the pipeline works; the full results, over 20 seeds, are in "
        "docs/results/.\n\n"
    )


def write_report(
    root: Path,
    metrics: Sequence[Metric],
    panels: Sequence[tuple[str, str]],
    steps: int,
    title: str,
    figure_name: str,
    order: Sequence[str] = (),
    training: TrainingCurve = EPISODE_LENGTH,
) -> tuple[Path, str]:
    """Draw the figure and build the table from the finished runs under ``root``.

    Args:
        training: the figure's first panel (see :func:`plot_learning`).

    Returns:
        The figure's path and the Markdown table.
    """
    arms = load_runs(root, order)
    if not arms:
        raise NoRunsError(f"no finished runs under {root}")
    figure = plot_learning(root / figure_name, arms, steps, panels, title, training=training)
    return figure, results_table(arms, metrics)


def plot_trajectories(
    path: Path,
    arms: Mapping[str, Sequence[tuple[Path, Mapping[str, Any]]]],
    title: str,
    file: str = "trajectories.npz",
    episodes: int = 3,
) -> Path:
    """Evaluation paths in 3-D: one panel per arm, its first run (lowest seed).

    Each run's ``file`` (NumPy ``.npz``) holds ``positions``, shape ``(E, T, 3)`` (NaN after an
    episode's end, so episodes of different lengths share one array), and ``goals``, shape
    ``(E, 3)``. Up to ``episodes`` of them are drawn: the path, its start (circle) and its goal
    (star) in one colour per episode. Arms whose runs left no such file are skipped.

    Raises:
        NoRunsError: no run of any arm left the file (a FileNotFoundError).
    """
    plt = pyplot()

    found = {arm: runs[0][0] / file for arm, runs in arms.items() if (runs[0][0] / file).exists()}
    if not found:
        raise NoRunsError(f"no run left {file}")
    fig = plt.figure(figsize=(4.6 * len(found), 4.4))
    for index, (arm, data_path) in enumerate(found.items()):
        with np.load(data_path) as data:
            positions, goals = data["positions"][:episodes], data["goals"][:episodes]
        axis = fig.add_subplot(1, len(found), index + 1, projection="3d")
        for episode, (path_xyz, goal) in enumerate(zip(positions, goals, strict=True)):
            colour = f"C{episode}"
            axis.plot(*path_xyz.T, color=colour, linewidth=1.2)
            axis.scatter(*path_xyz[0], color=colour, marker="o", s=25)
            axis.scatter(*goal, color=colour, marker="*", s=120, edgecolors="black")
        axis.set_title(f"{arm} ({data_path.parent.name})", fontsize="medium")
        axis.set_xlabel("x [m]")
        axis.set_ylabel("y [m]")
        axis.set_zlabel("z [m]")
    fig.suptitle(title, fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
