"""The summary of a sweep folder: per cell the case study's table and learning curves, and a
sensitivity plot for each swept setting (:func:`summarize`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from stlreward.experiments.plotting import pyplot
from stlreward.experiments.records import ExperimentError, NoRunsError, load_record
from stlreward.experiments.report import ARM_COLOURS, Metric, plot_learning, results_table
from stlreward.experiments.stats import mean_ci
from stlreward.experiments.sweep_config import (
    SWEEP_FILE,
    Sweep,
    saved_sweep,
    setting_names,
    shown,
    value_label,
)

__all__ = ["SUMMARY_FILE", "summarize"]

SUMMARY_FILE = "summary.md"


Runs = list[tuple[Path, dict[str, Any]]]


@dataclasses.dataclass(frozen=True)
class _CellRuns:
    tag: str
    values: Mapping[str, Any]
    arms: dict[str, Runs]


def _finished_cells(root: Path, sweep: Sweep) -> list[_CellRuns]:
    """The sweep's finished runs by cell (in grid order), then by arm, sorted by seed; a run
    that cells share (:meth:`Sweep.cell_specs`) is in each of them."""
    cells = []
    for cell in sweep.cells:
        runs = _CellRuns(cell.tag, cell.values, {})
        for spec in sweep.cell_specs(cell):
            record = load_record(root / spec.run_id)
            if record is not None:
                runs.arms.setdefault(spec.arm, []).append((root / spec.run_id, record))
        if runs.arms:
            cells.append(runs)
    return cells


def summarize(root: str | Path, metrics: Sequence[str] | None = None) -> Path:
    """Write ``summary.md`` of the finished runs of a sweep folder, with its figures.

    The runs are those of the sweep as ``sweep.json`` last defined it (folders of other runs
    are left out), as far as they have finished. For each cell: the case study's results table
    (mean [95 % CI] over seeds) and learning curves (``learning-<tag>.png``). For each swept
    setting with two values or more among the finished runs: ``sensitivity-<name>.png``, each
    metric against the setting's values.

    Args:
        root: the sweep's folder (with ``sweep.json``, as :func:`run_sweep` writes it).
        metrics: keys of the case study's metrics to plot against each swept setting
            (default: all of them).

    Returns:
        The path of ``summary.md``.

    Raises:
        ExperimentError: ``root`` is not a sweep folder, or a metric is unknown.
        NoRunsError: no run has finished yet (a FileNotFoundError).
    """
    root = Path(root)
    sweep = saved_sweep(root)
    case = sweep.case
    by_key = {metric.key: metric for metric in case.metrics}
    unknown = [key for key in metrics or () if key not in by_key]
    if unknown:
        raise ExperimentError(f"unknown metric {unknown[0]!r}; known: {', '.join(by_key)}")
    chosen = [by_key[key] for key in metrics] if metrics else list(case.metrics)
    grid = sweep.grid
    cells = _finished_cells(root, sweep)
    if not cells:
        raise NoRunsError(f"no finished runs under {root}")
    names = setting_names(list(grid))
    finished = len({path for cell in cells for runs in cell.arms.values() for path, _ in runs})
    described = "; ".join(
        f"`{key}` = {', '.join(shown(v) for v in values)}" for key, values in grid.items()
    )
    if not sweep.is_product:
        described = f"{len(sweep.grids)} grids, each cell below with its own settings ({described})"
    lines = [
        f"# Sweep: {case.name}",
        "",
        f"Settings: `{root / SWEEP_FILE}`. Grid: {described or 'none (one cell)'}. "
        f"Finished runs: {finished} of {len(sweep.run_specs())} (failed and unfinished runs "
        "are left out; run the sweep again to finish them). Each table entry: mean [95 % CI] over "
        "seeds, with (k/n) where only k of the n runs have the metric (steps to solve: the "
        "runs that solved).",
    ]
    if len(sweep.run_specs()) < sum(len(sweep.cell_specs(cell)) for cell in sweep.cells):
        lines[-1] += (
            " An arm that does not read a swept setting ran once for the cells that differ "
            "only there, and is shown in each of them."
        )
    # A setting's effect reads along the others only where the cells are one product.
    for key in grid if sweep.is_product else ():
        if len({value_label(cell.values[key]) for cell in cells}) < 2:
            continue
        figure = _plot_sensitivity(
            root / f"sensitivity-{names[key]}.png", cells, key, list(grid), chosen
        )
        lines += [
            "",
            f"## Sensitivity to `{key}`",
            "",
            f"![sensitivity to {names[key]}]({figure.name})",
            "",
            "Mean over seeds with 95 % CI error bars (none with one seed); one line per arm"
            + (" and values of the other swept settings." if len(grid) > 1 else "."),
        ]
    lines += ["", "## Cells"]
    for cell in cells:
        steps = max(
            run[1]["spec"]["params"]["steps"] for runs in cell.arms.values() for run in runs
        )
        title = f"{case.name}: {cell.tag or 'base settings'}"
        figure = plot_learning(
            root / f"learning-{cell.tag or 'base'}.png",
            cell.arms,
            steps,
            case.panels,
            title,
            training=case.training,
        )
        lines += [
            "",
            f"### {cell.tag or 'base settings'}",
            "",
            results_table(cell.arms, case.metrics),
            "",
            f"![learning curves]({figure.name})",
        ]
    summary = root / SUMMARY_FILE
    summary.write_text("\n".join(lines) + "\n")
    return summary


def _plot_sensitivity(
    path: Path,
    cells: Sequence[_CellRuns],
    key: str,
    keys: Sequence[str],
    metrics: Sequence[Metric],
) -> Path:
    """Each metric against the values of the swept setting ``key``: one panel per metric.

    One line per arm and combination of the other swept settings' values (``keys`` are all
    of them); each point is the mean over seeds with its 95 % confidence interval as error bar.
    Numbers go on a numeric axis (logarithmic when they are positive and span a factor of 10
    or more), other values on evenly spaced ticks in grid order. A point where only k of the
    n runs have the metric (steps to solve) is marked k/n.
    """
    plt = pyplot()
    from matplotlib.transforms import ScaledTranslation

    names = setting_names(list(keys))
    xs = list({value_label(cell.values[key]): cell.values[key] for cell in cells}.values())
    numeric = all(isinstance(x, int | float) and not isinstance(x, bool) for x in xs)
    position = {value_label(x): (x if numeric else index) for index, x in enumerate(xs)}
    series: dict[tuple[str, str], list[tuple[Any, Runs]]] = {}
    for cell in cells:
        rest = ", ".join(f"{names[k]}={value_label(cell.values[k])}" for k in keys if k != key)
        for arm, runs in cell.arms.items():
            series.setdefault((arm, rest), []).append((cell.values[key], runs))
    others = dict.fromkeys(rest for _, rest in series)
    styles = {rest: ("-", "--", ":", "-.")[index % 4] for index, rest in enumerate(others)}
    arms = dict.fromkeys(arm for arm, _ in series)
    colours = {arm: ARM_COLOURS.get(arm, f"C{index}") for index, arm in enumerate(arms)}

    columns = min(3, len(metrics))
    rows = math.ceil(len(metrics) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(5.0 * columns, 3.8 * rows), squeeze=False)
    for axis, metric in zip(axes.flat, metrics, strict=False):
        for index, ((arm, rest), points) in enumerate(series.items()):
            # Series side by side (in inches, so on a log axis too): error bars stay visible.
            shift = (index - (len(series) - 1) / 2) * 0.05
            transform = axis.transData + ScaledTranslation(shift, 0.0, fig.dpi_scale_trans)
            at, mean, low, high = [], [], [], []
            for value, runs in points:
                present = [
                    float(run[1]["result"][metric.key]) * metric.scale
                    for run in runs
                    if run[1]["result"].get(metric.key) is not None
                ]
                m, lo, hi = mean_ci(present)
                at.append(position[value_label(value)])
                mean.append(m)
                # one seed (or one value present) has no interval: no error bar
                low.append(0.0 if math.isnan(lo) else m - lo)
                high.append(0.0 if math.isnan(hi) else hi - m)
                if present and len(present) < len(runs):  # e.g. steps to solve: runs that solved
                    axis.annotate(
                        f"{len(present)}/{len(runs)}",
                        (at[-1], m),
                        xycoords=transform,
                        xytext=(3, 3),
                        textcoords="offset points",
                        fontsize="x-small",
                        color=colours[arm],
                    )
            bars = axis.errorbar(
                at,
                mean,
                yerr=[low, high],
                color=colours[arm],
                linestyle=styles[rest],
                marker="o",
                markersize=4,
                capsize=3,
                label=arm + (f", {rest}" if rest else ""),
            )
            for artist in bars.get_children():  # shifted after drawing: autoscaling saw the data
                artist.set_transform(transform)
        if numeric and min(xs) > 0 and max(xs) >= 10 * min(xs):
            axis.set_xscale("log")
        axis.set_xticks([position[value_label(x)] for x in xs], [value_label(x) for x in xs])
        axis.minorticks_off()
        axis.set_xlabel(key)
        axis.set_ylabel(metric.label)
        axis.grid(alpha=0.3)
    for axis in list(axes.flat)[len(metrics) :]:
        axis.set_visible(False)
    axes.flat[0].legend(fontsize="small")
    fig.suptitle(f"Sensitivity to {key} (mean over seeds, 95 % CI)", fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
