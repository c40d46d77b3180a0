"""Sweeps: a case study's arms × seeds in every cell of a grid of settings, and their summary.

A sweep file (TOML) names the case study, the base settings of its config and the grid::

    experiment = "cartpole"      # or "quadrotor", or "package.module:ConfigClass" of your own
    num_cpus = 1                 # Ray backend: CPUs each run reserves
    max_retries = 3              # Ray backend: restarts of a run whose worker died

    [base]                       # any setting of the case study's config (CartPoleConfig, ...)
    arms = ["vanilla", "bhnr"]
    seeds = 5

    [grid]                       # setting = [values]; every combination of values is a cell
    shaping.partial_length = [5, 15, 50]
    shaping.semantics = ["classical", "filtering"]

Every cell × arm × seed is one run (:class:`~stlreward.experiments.runner.RunSpec`), tagged with
the cell's values so that its folder name is readable and unique:
``bhnr__partial_length=15__semantics=filtering__seed3``. A setting is named by its last part
unless two swept settings share it (then by its dotted path); a value that is not short and
plain (a spec, say) by ``h`` and 8 hex digits of its hash. The runs' folders and resumption are
the runner's: a sweep started again runs only what is missing, on either backend.

:func:`summarize` turns the finished runs of a sweep folder into the case study's table and
learning curves for each cell, and a sensitivity plot for each swept setting.

Example:
    >>> from stlreward.experiments.sweep import sweep_from_mapping
    >>> sweep = sweep_from_mapping({
    ...     "experiment": "cartpole",
    ...     "base": {"arms": ["bhnr"], "seeds": 2},
    ...     "grid": {"shaping": {"partial_length": [5, 15]}},
    ... })
    >>> [spec.run_id for spec in sweep.run_specs()]  # doctest: +NORMALIZE_WHITESPACE
    ['bhnr__partial_length=5__seed0', 'bhnr__partial_length=5__seed1',
     'bhnr__partial_length=15__seed0', 'bhnr__partial_length=15__seed1']
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import importlib
import itertools
import json
import math
import re
import tomllib
import typing
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

from stlreward.experiments.arms import RUN_AXES
from stlreward.experiments.config import ConfigError, from_mapping, to_mapping
from stlreward.experiments.report import (
    ARM_COLOURS,
    EPISODE_LENGTH,
    Metric,
    TrainingCurve,
    plot_learning,
    results_table,
)
from stlreward.experiments.runner import (
    Backend,
    ExperimentError,
    LocalBackend,
    NoRunsError,
    Record,
    RunSpec,
    load_record,
    run_all,
    write_json_atomic,
)
from stlreward.experiments.stats import mean_ci

__all__ = [
    "CASE_STUDIES",
    "CaseStudy",
    "Cell",
    "Sweep",
    "SweepSettings",
    "case_study",
    "load_sweep",
    "run_sweep",
    "summarize",
    "sweep_from_mapping",
]

SWEEP_FILE = "sweep.json"
SUMMARY_FILE = "summary.md"
CASE_STUDIES = {
    "cartpole": "stlreward.experiments.cartpole:CartPoleConfig",
    "quadrotor": "stlreward.experiments.quadrotor:QuadrotorConfig",
}
"""Case studies by name: ``module:ConfigClass``, the module holding ``run_specs``, ``train``..."""
# A grid cannot sweep the fields that choose runs (arms and seeds are every cell's own axes,
# workers how many run at once).
AXES = RUN_AXES
_PLAIN = re.compile(r"[A-Za-z0-9.+_-]{1,32}")


# ----------------------------------------------------------------------------------------------
# Case studies


@dataclasses.dataclass(frozen=True)
class CaseStudy:
    """What a sweep needs of a case study: its config, its runs, and how to report them.

    Attributes:
        name: as the sweep file names it (``"cartpole"`` or ``"module:ConfigClass"``).
        config_class: the case study's config dataclass.
        run_specs: a config to its runs (one per arm and seed).
        function: the run function, ``"module:train"``.
        metrics: the results table's columns.
        panels: the learning figure's evaluation panels.
        order: the arms, in the order of tables and legends.
        training: the learning figure's first panel.
    """

    name: str
    config_class: type[Any]
    run_specs: Callable[[Any], list[RunSpec]]
    function: str
    metrics: Sequence[Metric]
    panels: Sequence[tuple[str, str]]
    order: Sequence[str]
    training: TrainingCurve = EPISODE_LENGTH


def case_study(name: str) -> CaseStudy:
    """The case study ``name``: one of :data:`CASE_STUDIES`, or ``"module:ConfigClass"``.

    The module must define ``run_specs(config)``, ``train(spec, context)``, ``METRICS``,
    ``PANELS`` and ``ARMS`` (and may define ``TRAINING``), as the case studies of
    ``stlreward.experiments`` do; its runs' params hold ``steps``, and its config the axes
    ``arms``, ``seeds`` and ``workers``.

    Raises:
        ConfigError: no such case study or module, or the module lacks one of those names.
    """
    target = CASE_STUDIES.get(name, name)
    module_name, _, class_name = target.partition(":")
    known = ", ".join(CASE_STUDIES)
    if not class_name:
        raise ConfigError(f"unknown experiment {name!r}; known: {known}, or 'module:ConfigClass'")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name is None or not f"{module_name}.".startswith(f"{error.name}."):
            raise  # the module exists; one of its own imports is missing
        raise ConfigError(f"experiment {name!r}: no module {module_name!r}") from error
    missing = [
        attr
        for attr in (class_name, "run_specs", "train", "METRICS", "PANELS", "ARMS")
        if not hasattr(module, attr)
    ]
    if missing:
        raise ConfigError(f"experiment {name!r}: {module_name} has no {', '.join(missing)}")
    return CaseStudy(
        name=name,
        config_class=getattr(module, class_name),
        run_specs=module.run_specs,
        function=f"{module_name}:train",
        metrics=module.METRICS,
        panels=module.PANELS,
        order=module.ARMS,
        training=getattr(module, "TRAINING", EPISODE_LENGTH),
    )


# ----------------------------------------------------------------------------------------------
# The sweep file


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """The sweep file's own settings (its top-level keys besides ``[base]`` and ``[grid]``)."""

    experiment: str = "cartpole"
    """the case study: cartpole, quadrotor, or "package.module:ConfigClass" of your own"""
    num_cpus: float = 1.0
    """Ray backend: CPUs each run reserves, and its torch threads (the local backend runs the
    base config's ``workers`` runs at once, with one thread each)"""
    max_retries: int = 3
    """Ray backend: restarts of a run whose worker process or node died, before it is recorded
    as a failed run"""

    def __post_init__(self) -> None:
        if self.num_cpus <= 0 or self.max_retries < 0:
            raise ConfigError(
                "num_cpus must be positive and max_retries not negative, received "
                f"{self.num_cpus}, {self.max_retries}"
            )


@dataclasses.dataclass(frozen=True)
class Cell:
    """One combination of the grid's values.

    Attributes:
        values: each swept setting (dotted path) to its value here (JSON values).
        tag: the words of the cell's run ids, e.g. ``"partial_length=15__semantics=smooth"``.
        config: the case study's config of the cell (base settings and these values).
    """

    values: Mapping[str, Any]
    tag: str
    config: Any


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A sweep, checked and resolved: its case study, base config, grid and cells."""

    settings: SweepSettings
    case: CaseStudy
    base: Any
    """the case study's config of the base settings"""
    grid: Mapping[str, tuple[Any, ...]]
    """each swept setting (dotted path) to its values, as the config converted them"""
    cells: tuple[Cell, ...]

    def run_specs(self) -> list[RunSpec]:
        """Every cell × arm × seed, tagged with its cell."""
        return [
            dataclasses.replace(spec, tag=cell.tag)
            for cell in self.cells
            for spec in self.case.run_specs(cell.config)
        ]

    def to_json(self) -> dict[str, Any]:
        """The sweep as JSON values (``sweep.json``): settings, resolved base config and grid."""
        return {
            **to_mapping(self.settings),
            "base": to_mapping(self.base),
            # pairs, not a mapping: JSON files here are written with sorted keys, and the
            # grid's order is the order of the run ids' words and of the summary's cells
            "grid": [{"setting": key, "values": list(values)} for key, values in self.grid.items()],
        }

    def backend(
        self,
        kind: Literal["local", "ray"] = "local",
        *,
        address: str | None = None,
        workers: int | None = None,
    ) -> Backend:
        """The backend to run the sweep on, with the sweep's settings.

        Args:
            kind: ``"local"`` (processes on this machine) or ``"ray"``.
            address: the Ray cluster (``"auto"``, ``"ray://host:10001"``, …); None starts a
                local Ray instance.
            workers: runs at once on the local backend (default: the base config's workers).

        Raises:
            DependencyNotInstalled: ``kind`` is ``"ray"`` and Ray is not installed.
            ExperimentError: an address for the local backend, or workers for Ray.
        """
        if kind == "ray":
            if workers is not None:
                raise ExperimentError(
                    "workers applies to the local backend; on Ray, each run reserves the "
                    "sweep's num_cpus and Ray runs as many at once as the cluster holds"
                )
            from stlreward.experiments.backends import RayBackend

            settings = self.settings
            return RayBackend(address, settings.num_cpus, settings.max_retries)
        if address is not None:
            raise ExperimentError("a Ray address applies to the Ray backend")
        return LocalBackend(workers if workers is not None else int(self.base.workers))


def load_sweep(path: str | Path) -> Sweep:
    """The sweep of the TOML file at ``path``.

    Raises:
        ConfigError: the file is not valid TOML, or a key or value does not fit the case
            study's config (the message names it).
        FileNotFoundError: no such file.
    """
    with open(path, "rb") as handle:
        try:
            data = tomllib.load(handle)
        except tomllib.TOMLDecodeError as error:
            raise ConfigError(f"{path}: {error}") from None
    return sweep_from_mapping(data, where=str(path))


def sweep_from_mapping(data: Mapping[str, Any], where: str = "sweep") -> Sweep:
    """The sweep of a mapping laid out as a sweep file (see the module's docstring).

    Raises:
        ConfigError: a key or value does not fit; the message names it and where it is.
    """
    data = dict(data)
    base_data, grid_data = data.pop("base", {}), data.pop("grid", {})
    for name, table in (("base", base_data), ("grid", grid_data)):
        if not isinstance(table, Mapping):
            raise ConfigError(f"{where}: {name} must be a table, received {table!r}")
    known = [f.name for f in dataclasses.fields(SweepSettings)] + ["base", "grid"]
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(known)}")
    settings = from_mapping(SweepSettings, data, where)
    case = case_study(settings.experiment)
    base = _config(case.config_class, base_data, f"{where}: base")
    grid: dict[str, tuple[Any, ...]] = {}
    for key, values in _flatten(grid_data, where).items():
        _check_key(case.config_class, key, where)
        if _lookup(base_data, key) is not _MISSING:
            raise ConfigError(f"{where}: {key} is set in both base and grid; keep one")
        grid[key] = _converted(case.config_class, base_data, key, values, where)
    return Sweep(settings, case, base, grid, _cells(case.config_class, base_data, grid, where))


def _flatten(grid: Mapping[str, Any], where: str, prefix: str = "") -> dict[str, list[Any]]:
    """``{"shaping": {"a": [1]}}`` and ``{"shaping.a": [1]}`` both to ``{"shaping.a": [1]}``."""
    out: dict[str, list[Any]] = {}
    for key, value in grid.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, where, f"{path}."))
        elif isinstance(value, list) and value:
            out[path] = value
        else:
            raise ConfigError(
                f"{where}: grid {path} must be a non-empty list of values, received {value!r}"
            )
    return out


def _check_key(config_class: type[Any], key: str, where: str) -> None:
    """Raise unless ``key`` (a dotted path) names a setting of a run in ``config_class``."""
    if key in AXES:
        raise ConfigError(
            f"{where}: grid {key}: arms and seeds are every cell's own axes and workers is "
            "not a setting of a run; set them in base"
        )
    section: Any = config_class
    parts = key.split(".")
    for depth, part in enumerate(parts):
        fields = {f.name: f for f in dataclasses.fields(section)}
        inside = ".".join(parts[:depth]) or "the config"
        if part not in fields:
            raise ConfigError(
                f"{where}: grid {key}: {inside} has no setting {part!r}; known: "
                f"{', '.join(sorted(fields))}"
            )
        section = typing.get_type_hints(section)[part]
        last = depth == len(parts) - 1
        if last and dataclasses.is_dataclass(section):
            first = dataclasses.fields(section)[0].name
            raise ConfigError(
                f"{where}: grid {key} is a section; sweep one of its settings, e.g. {key}.{first}"
            )
        if not last and not dataclasses.is_dataclass(section):
            raise ConfigError(f"{where}: grid {key}: {'.'.join(parts[: depth + 1])} is a setting")


_MISSING = object()


def _lookup(data: Mapping[str, Any], key: str) -> Any:
    """The value at a dotted path of nested mappings, or ``_MISSING``."""
    value: Any = data
    for part in key.split("."):
        if not isinstance(value, Mapping) or part not in value:
            return _MISSING
        value = value[part]
    return value


def _with(data: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of nested mappings with the values at the given dotted paths set."""
    out = copy.deepcopy(dict(data))
    for key, value in values.items():
        *sections, name = key.split(".")
        table = out
        for section in sections:
            table = table.setdefault(section, {})
        table[name] = value
    return out


def _config(config_class: type[Any], data: Mapping[str, Any], where: str) -> Any:
    """``from_mapping``, with ``where`` also on the errors of the config's own checks."""
    try:
        return from_mapping(config_class, data, where)
    except ConfigError as error:
        if str(error).startswith(where):
            raise
        raise ConfigError(f"{where}: {error}") from error


def _converted(
    config_class: type[Any], base: Mapping[str, Any], key: str, values: list[Any], where: str
) -> tuple[Any, ...]:
    """The values of one swept setting as the config reads them (1 → 1.0 for a float)."""
    converted, labels = [], set()
    for value in values:
        config = _config(config_class, _with(base, {key: value}), f"{where}: grid {key}")
        resolved = _lookup(to_mapping(config), key)
        label = _label(resolved)
        if label in labels:
            raise ConfigError(f"{where}: grid {key} lists {resolved!r} twice")
        labels.add(label)
        converted.append(resolved)
    return tuple(converted)


def _names(keys: Sequence[str]) -> dict[str, str]:
    """Each dotted path's name in run ids: its last part, unless two paths share that."""
    last = [key.rsplit(".", 1)[-1] for key in keys]
    return {
        key: name if last.count(name) == 1 else key for key, name in zip(keys, last, strict=True)
    }


def _text(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, list):
        return "-".join(_text(item) for item in value)  # net_arch [64, 64] → 64-64
    return json.dumps(value)  # 15, 0.001, 1e-05, true


def _label(value: Any) -> str:
    """A value as it appears in a folder name: verbatim if short and plain, else hashed."""
    text = _text(value)
    if _PLAIN.fullmatch(text):
        return text
    digest = hashlib.sha1(json.dumps(value, sort_keys=True).encode()).hexdigest()
    return f"h{digest[:8]}"


def _shown(value: Any) -> str:
    """A value as the summary shows it: its label, and its text where the label is a hash."""
    label, text = _label(value), _text(value)
    return label if label == text else f"{label} (`{text}`)"


def _cells(
    config_class: type[Any],
    base: Mapping[str, Any],
    grid: Mapping[str, tuple[Any, ...]],
    where: str,
) -> tuple[Cell, ...]:
    names = _names(list(grid))
    cells = []
    for combination in itertools.product(*grid.values()):
        values = dict(zip(grid, combination, strict=True))
        tag = "__".join(f"{names[key]}={_label(value)}" for key, value in values.items())
        config = _config(config_class, _with(base, values), f"{where}: cell {tag}")
        cells.append(Cell(values, tag, config))
    return tuple(cells)


def run_sweep(
    sweep: Sweep, out: str | Path, *, backend: Backend | None = None, quiet: bool = False
) -> list[Record]:
    """Run (or resume) every run of the sweep into ``out``; return the finished runs' records.

    Writes ``out/sweep.json`` (the resolved sweep, for :func:`summarize`) first, then each run
    into ``out/<run_id>/``, as :func:`~stlreward.experiments.runner.run_all` does.

    Args:
        backend: where the runs execute (default: ``sweep.backend()``, local processes).

    Raises:
        ExperimentError: ``out`` holds a finished run of the same name with other settings.
    """
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    write_json_atomic(root / SWEEP_FILE, sweep.to_json())
    return run_all(
        sweep.run_specs(),
        sweep.case.function,
        root,
        backend=backend if backend is not None else sweep.backend(),
        quiet=quiet,
    )


# ----------------------------------------------------------------------------------------------
# The summary


Runs = list[tuple[Path, dict[str, Any]]]


@dataclasses.dataclass(frozen=True)
class _CellRuns:
    tag: str
    values: Mapping[str, Any]
    arms: dict[str, Runs]


def _saved_sweep(root: Path) -> Sweep:
    """The sweep that last ran into ``root``, rebuilt from its ``sweep.json``."""
    path = root / SWEEP_FILE
    try:
        info = json.loads(path.read_text())
    except FileNotFoundError:
        raise ExperimentError(f"{root} is not a sweep folder: it has no {SWEEP_FILE}") from None
    grid = {item["setting"]: item["values"] for item in info.pop("grid")}
    base = info.pop("base")
    for key in grid:  # the resolved base holds every setting, the swept ones too
        *sections, name = key.split(".")
        table = base
        for section in sections:
            table = table[section]
        del table[name]
    return sweep_from_mapping({**info, "base": base, "grid": grid}, where=str(path))


def _finished_cells(root: Path, sweep: Sweep) -> list[_CellRuns]:
    """The sweep's finished runs by cell (in grid order), then by arm, sorted by seed."""
    specs = sweep.run_specs()
    cells = {cell.tag: _CellRuns(cell.tag, cell.values, {}) for cell in sweep.cells}
    for spec in specs:
        record = load_record(root / spec.run_id)
        if record is not None:
            cells[spec.tag].arms.setdefault(spec.arm, []).append((root / spec.run_id, record))
    return [cell for cell in cells.values() if cell.arms]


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
    sweep = _saved_sweep(root)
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
    names = _names(list(grid))
    finished = sum(len(runs) for cell in cells for runs in cell.arms.values())
    described = "; ".join(
        f"`{key}` = {', '.join(_shown(v) for v in values)}" for key, values in grid.items()
    )
    lines = [
        f"# Sweep: {case.name}",
        "",
        f"Settings: `{root / SWEEP_FILE}`. Grid: {described or 'none (one cell)'}. "
        f"Finished runs: {finished} of {len(sweep.run_specs())} (failed and unfinished runs "
        "are left out; run the sweep again to finish them). Each table entry: mean [95 % CI] over "
        "seeds, with (k/n) where only k of the n runs have the metric (steps to solve: the "
        "runs that solved).",
    ]
    for key in grid:
        if len({_label(cell.values[key]) for cell in cells}) < 2:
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.transforms import ScaledTranslation

    names = _names(list(keys))
    xs = list({_label(cell.values[key]): cell.values[key] for cell in cells}.values())
    numeric = all(isinstance(x, int | float) and not isinstance(x, bool) for x in xs)
    position = {_label(x): (x if numeric else index) for index, x in enumerate(xs)}
    series: dict[tuple[str, str], list[tuple[Any, Runs]]] = {}
    for cell in cells:
        rest = ", ".join(f"{names[k]}={_label(cell.values[k])}" for k in keys if k != key)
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
                at.append(position[_label(value)])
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
        axis.set_xticks([position[_label(x)] for x in xs], [_label(x) for x in xs])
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
