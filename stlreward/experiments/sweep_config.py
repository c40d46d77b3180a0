"""Sweep files: a case study's base settings and a grid of them, checked and resolved.

A sweep file (TOML) names the case study, the base settings of its config and the grid::

    experiment = "cartpole"      # a registered case study, or "package.module:NAME" of your own
    num_cpus = 1                 # Ray backend: CPUs each run reserves
    max_retries = 3              # Ray backend: restarts of a run whose worker died

    [base]                       # any setting of the case study's config (CartPoleConfig, ...)
    arms = ["vanilla", "bhnr"]
    seeds = 5

    [grid]                       # setting = [values]; every combination of values is a cell
    shaping.partial_length = [5, 15, 50]
    shaping.semantics = ["classical", "filtering"]

A comparison whose arms need settings of their own (a semantics with the scaling and terminal
reward it needs, a spec variant with fewer seeds) is not one product: ``[[grid]]`` tables list
several grids, each with its own ``arms`` and ``seeds`` if it sets them, and the sweep's cells
are those of every grid, in file order::

    [[grid]]                     # the reference: the base settings, one cell
    arms = ["vanilla"]

    [[grid]]
    arms = ["bhnr"]
    seeds = 5
    shaping.semantics = ["agm", "cumulative"]

Every cell × arm × seed is one run (:class:`~stlreward.experiments.records.RunSpec`), tagged with
the cell's values so that its folder name is readable and unique:
``bhnr__partial_length=15__semantics=filtering__seed3``. A setting is named by its last part
unless two swept settings share it (then by its dotted path); a value that is not short and
plain (a spec, say) by ``h`` and 8 hex digits of its hash. An arm that does not read a swept
setting (:attr:`~stlreward.experiments.registry.CaseStudy.reads`: vanilla reads no ``shaping``
setting) runs without it: its tag does not name it and its params leave it out, so the cells
that differ only there share one run.

Example:
    >>> from stlreward.experiments.sweep_config import sweep_from_mapping
    >>> sweep = sweep_from_mapping({
    ...     "experiment": "cartpole",
    ...     "base": {"arms": ["vanilla", "bhnr"], "seeds": 1},
    ...     "grid": {"shaping": {"partial_length": [5, 15]}},
    ... })
    >>> [spec.run_id for spec in sweep.run_specs()]  # doctest: +NORMALIZE_WHITESPACE
    ['vanilla__seed0', 'bhnr__partial_length=5__seed0', 'bhnr__partial_length=15__seed0']
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

from stlreward.experiments import registry
from stlreward.experiments.arms import RUN_AXES
from stlreward.experiments.backends import Backend, LocalBackend
from stlreward.experiments.config import ConfigError, from_mapping, settings, to_mapping
from stlreward.experiments.records import ExperimentError, RunSpec
from stlreward.experiments.registry import CaseStudy

__all__ = [
    "SWEEP_FILE",
    "GRID_RUNS",
    "Cell",
    "Grid",
    "Sweep",
    "SweepSettings",
    "load_sweep",
    "saved_sweep",
    "setting_names",
    "shown",
    "sweep_from_mapping",
    "value_label",
]

SWEEP_FILE = "sweep.json"
"""The resolved sweep in its output folder (:meth:`Sweep.to_json`), for the summary."""
# A grid cannot sweep the fields that choose runs (arms and seeds are every cell's own axes,
# workers how many run at once).
AXES = RUN_AXES
_PLAIN = re.compile(r"[A-Za-z0-9.+_-]{1,32}")


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """The sweep file's own settings (its top-level keys besides ``[base]`` and ``[grid]``)."""

    experiment: str = "cartpole"
    """the case study: a registered name (cartpole, quadrotor, …), or "package.module:NAME" of
    a CaseStudy of your own"""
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
        tag: the words of the cell's run ids, e.g. ``"partial_length=15__semantics=smooth"``;
            in a ``[[grid]]`` sweep led by the cell's arms (``"bhnr__semantics=agm"``).
        config: the case study's config of the cell (base settings and these values).
    """

    values: Mapping[str, Any]
    tag: str
    config: Any


@dataclasses.dataclass(frozen=True)
class Grid:
    """One grid of a ``[[grid]]`` sweep: the runs it overrides and the settings it sweeps.

    Attributes:
        runs: ``arms`` and/or ``seeds`` of this grid's cells, in place of the base's.
        settings: each swept setting (dotted path) to its values, as the config converted them.
    """

    runs: Mapping[str, Any]
    settings: Mapping[str, tuple[Any, ...]]

    def to_json(self) -> dict[str, Any]:
        """The grid as ``sweep.json`` holds it (pairs keep the settings' order)."""
        return {
            **self.runs,
            "grid": [{"setting": k, "values": list(v)} for k, v in self.settings.items()],
        }


GRID_RUNS = ("arms", "seeds")
"""What a grid of a ``[[grid]]`` sweep may set for its own cells instead of the base."""


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A sweep, checked and resolved: its case study, base config, grid and cells."""

    settings: SweepSettings
    case: CaseStudy[Any]
    base: Any
    """the case study's config of the base settings"""
    grid: Mapping[str, tuple[Any, ...]]
    """each swept setting (dotted path) to its values, as the config converted them (over all
    grids of a ``[[grid]]`` sweep, in the order they first appear)"""
    cells: tuple[Cell, ...]
    grids: tuple[Grid, ...] = ()
    """a ``[[grid]]`` sweep's grids, in file order; empty for a single ``[grid]``, whose cells
    are the product of :attr:`grid`"""

    @property
    def is_product(self) -> bool:
        """Whether the cells are one product of :attr:`grid`'s values (a single ``[grid]``), so
        that each setting's effect can be read along the others."""
        return not self.grids

    def cell_specs(self, cell: Cell) -> list[RunSpec]:
        """The runs of one cell: every arm × seed, tagged with the cell's values it reads.

        An arm that does not read a swept setting runs without it: its params leave it out (the
        run function sees the default, which it ignores) and its tag does not name it, so every
        cell that differs only there holds the same run.
        """
        names = setting_names(list(self.grid))
        specs = []
        for spec in self.case.run_specs(cell.config):
            read = [key for key in cell.values if self.case.reads(spec.arm, key)]
            params = _without(spec.params, [key for key in cell.values if key not in read])
            tag = "__".join(_word(names[key], cell.values[key]) for key in read)
            specs.append(dataclasses.replace(spec, params=params, tag=tag))
        return specs

    def run_specs(self) -> list[RunSpec]:
        """Every run of the sweep, once: each cell's (:meth:`cell_specs`), in grid order."""
        runs = {spec.run_id: spec for cell in self.cells for spec in self.cell_specs(cell)}
        return list(runs.values())

    def to_json(self) -> dict[str, Any]:
        """The sweep as JSON values (``sweep.json``): settings, resolved base config and grid."""
        return {
            **to_mapping(self.settings),
            "base": to_mapping(self.base),
            # pairs, not a mapping: JSON files here are written with sorted keys, and the
            # grid's order is the order of the run ids' words and of the summary's cells
            "grid": [{"setting": key, "values": list(values)} for key, values in self.grid.items()],
            **({"grids": [group.to_json() for group in self.grids]} if self.grids else {}),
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
    tables = [("base", base_data)]
    if isinstance(grid_data, list):
        if not grid_data:
            raise ConfigError(f"{where}: [[grid]] lists no grid")
        tables += [(f"grid {i + 1}", table) for i, table in enumerate(grid_data)]
    else:
        tables.append(("grid", grid_data))
    for name, table in tables:
        if not isinstance(table, Mapping):
            raise ConfigError(f"{where}: {name} must be a table, received {table!r}")
    known = [f.name for f in dataclasses.fields(SweepSettings)] + ["base", "grid"]
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(known)}")
    settings = from_mapping(SweepSettings, data, where)
    case = registry.get(settings.experiment)
    base = _config(case.config_class, base_data, f"{where}: base")
    if not isinstance(grid_data, list):
        grid = _settings(case.config_class, base_data, grid_data, where)
        return Sweep(settings, case, base, grid, _cells(case.config_class, base_data, grid, where))
    grids: list[Grid] = []
    cells: list[Cell] = []
    union: dict[str, list[Any]] = {}
    seen: dict[str, int] = {}  # a cell's tag: the grid that has it
    for number, table in enumerate(grid_data, start=1):
        here = f"{where}: grid {number}"
        runs = {key: table[key] for key in GRID_RUNS if key in table}
        rest = {key: value for key, value in table.items() if key not in GRID_RUNS}
        grid_base = _with(base_data, runs)
        group = Grid(runs, _settings(case.config_class, grid_base, rest, here))
        grids.append(group)
        for product_cell in _cells(case.config_class, grid_base, group.settings, here):
            # named by its arms too: grids with other arms may sweep nothing or the same values
            arms_word = ",".join(product_cell.config.arms)
            tag = "__".join(word for word in (arms_word, product_cell.tag) if word)
            cell = dataclasses.replace(product_cell, tag=tag)
            if cell.tag in seen:
                raise ConfigError(
                    f"{here}: two grids give a cell the same arms and settings ({cell.tag},"
                    f" as grid {seen[cell.tag]} does); their runs would share folders: merge them"
                )
            seen[cell.tag] = number
            cells.append(cell)
        for key, values in group.settings.items():
            known = union.setdefault(key, [])
            labels = {value_label(value) for value in known}
            known += [value for value in values if value_label(value) not in labels]
    union_grid = {key: tuple(values) for key, values in union.items()}
    return Sweep(settings, case, base, union_grid, tuple(cells), tuple(grids))


def _settings(
    config_class: type[Any], base_data: Mapping[str, Any], table: Mapping[str, Any], where: str
) -> dict[str, tuple[Any, ...]]:
    """One grid's swept settings, checked against the config and converted as it reads them."""
    grid: dict[str, tuple[Any, ...]] = {}
    flat = _flatten(table, where)
    for key, values in flat.items():
        _check_key(config_class, key, where)
        if _lookup(base_data, key) is not _MISSING:
            raise ConfigError(f"{where}: {key} is set in both base and grid; keep one")
        # with the grid's other settings at their first values: settings valid only together
        # (a semantics and the scales it needs) are converted together
        others = {other: first for other, (first, *_) in flat.items() if other != key}
        grid[key] = _converted(config_class, _with(base_data, others), key, values, where)
    return grid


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
        known = settings(section)
        inside = ".".join(parts[:depth]) or "the config"
        if part not in known:
            raise ConfigError(
                f"{where}: grid {key}: {inside} has no setting {part!r}; known: "
                f"{', '.join(sorted(known))}"
            )
        section = known[part]
        last = depth == len(parts) - 1
        if last and dataclasses.is_dataclass(section):
            first = next(iter(settings(known[part])))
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


def _without(data: Mapping[str, Any], keys: Sequence[str]) -> dict[str, Any]:
    """A deep copy of nested mappings without the values at the given dotted paths."""
    out = copy.deepcopy(dict(data))
    for key in keys:
        *sections, name = key.split(".")
        table = out
        for section in sections:
            table = table[section]
        del table[name]
    return out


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
        label = value_label(resolved)
        if label in labels:
            raise ConfigError(f"{where}: grid {key} lists {resolved!r} twice")
        labels.add(label)
        converted.append(resolved)
    return tuple(converted)


def setting_names(keys: Sequence[str]) -> dict[str, str]:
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


def value_label(value: Any) -> str:
    """A value as it appears in a folder name: verbatim if short and plain, else hashed."""
    text = _text(value)
    if _PLAIN.fullmatch(text):
        return text
    digest = hashlib.sha1(json.dumps(value, sort_keys=True).encode()).hexdigest()
    return f"h{digest[:8]}"


def _word(name: str, value: Any) -> str:
    """A swept setting's word in run ids: ``partial_length=15``."""
    return f"{name}={value_label(value)}"


def shown(value: Any) -> str:
    """A value as the summary shows it: its label, and its text where the label is a hash."""
    label, text = value_label(value), _text(value)
    return label if label == text else f"{label} (`{text}`)"


def _cells(
    config_class: type[Any],
    base: Mapping[str, Any],
    grid: Mapping[str, tuple[Any, ...]],
    where: str,
) -> tuple[Cell, ...]:
    names = setting_names(list(grid))
    cells = []
    for combination in itertools.product(*grid.values()):
        values = dict(zip(grid, combination, strict=True))
        tag = "__".join(_word(names[key], value) for key, value in values.items())
        config = _config(config_class, _with(base, values), f"{where}: cell {tag}")
        cells.append(Cell(values, tag, config))
    return tuple(cells)


def saved_sweep(root: Path) -> Sweep:
    """The sweep that last ran into the folder ``root``, rebuilt from its ``sweep.json``.

    Raises:
        ExperimentError: ``root`` has no ``sweep.json``.
    """
    path = root / SWEEP_FILE
    try:
        info = json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ExperimentError(f"{root} is not a sweep folder: it has no {SWEEP_FILE}") from None
    except (ValueError, UnicodeDecodeError) as error:
        raise ExperimentError(f"{path} is not valid JSON ({error})") from None
    try:
        grid: Any = {item["setting"]: item["values"] for item in info.pop("grid")}
        # the resolved base holds every setting, the swept ones too
        base = _without(info.pop("base"), list(grid))
        grids = info.pop("grids", None)
        if grids is not None:
            # each grid's own arms and seeds override the base's, as in the file
            grid = [
                {
                    **{key: group[key] for key in GRID_RUNS if key in group},
                    **{item["setting"]: item["values"] for item in group["grid"]},
                }
                for group in grids
            ]
    except (AttributeError, KeyError, TypeError) as error:  # data, not code: named, not a trace
        raise ExperimentError(
            f"{path} is not a sweep's record (its grid or base is missing or malformed: "
            f"{type(error).__name__} {error}); run the sweep again to rewrite it"
        ) from None
    return sweep_from_mapping({**info, "base": base, "grid": grid}, where=str(path))
