"""The case studies: one typed contract (:class:`CaseStudy`) and the registry of them by name.

The command line (``stlreward experiment CASE``), sweep files (``experiment = "CASE"``) and the
sweep summary all find a case study here. The package's own, ``cartpole`` and ``quadrotor``, are
imported only when one is asked for (they import torch and Stable-Baselines3); a case study of
your own is added with :func:`register` (docs/adding_a_case_study.md), or named in a sweep file
by where it lives, ``"package.module:NAME"``.

Example:
    >>> from stlreward.experiments import registry
    >>> registry.names()[:2]
    ['cartpole', 'quadrotor']
    >>> registry.get("cartpol")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    stlreward.experiments.config.ConfigError: unknown experiment 'cartpol'; known: cartpole, ...
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Generic, Protocol, TypeVar

from stlreward.experiments import arms
from stlreward.experiments.config import ConfigError, to_mapping
from stlreward.experiments.records import BatchFunction, RunFunction, RunSpec, write_json_atomic
from stlreward.experiments.report import EPISODE_LENGTH, Metric, TrainingCurve
from stlreward.experiments.runner import run_all

__all__ = ["CaseConfig", "CaseStudy", "get", "names", "register"]


class CaseConfig(Protocol):
    """What the runner reads of every case study's config (its run axes and run length)."""

    @property
    def arms(self) -> Sequence[str]: ...

    @property
    def seeds(self) -> int: ...

    @property
    def workers(self) -> int: ...

    @property
    def steps(self) -> int: ...


C = TypeVar("C", bound=CaseConfig)

BUILT_IN = {
    "cartpole": "stlreward.studies.cartpole",
    "quadrotor": "stlreward.studies.quadrotor",
}
"""The package's case studies by name: the module whose ``CASE_STUDY`` each is."""
_REGISTERED: dict[str, CaseStudy[Any]] = {}


def reads_every_setting(arm: str, key: str) -> bool:
    """The default of :attr:`CaseStudy.reads`: every arm reads every setting."""
    return True


@dataclasses.dataclass(frozen=True)
class CaseStudy(Generic[C]):
    """A case study: its config, its run function, its report, and how sweeps summarise it.

    Its runs are one per arm and seed of a config (:meth:`run_specs`); each run's params are the
    config but for its run axes (``arms``, ``seeds``, ``first_seed``, ``workers``).

    Attributes:
        name: how the command line and sweep files name it (no ``:``).
        config_class: a frozen dataclass of its settings (docs/adding_a_case_study.md): the
            run axes ``arms`` (names), ``seeds``, ``workers`` (runs at once), optionally
            ``first_seed``, and ``steps`` (env steps per run); any sections of its own.
        train: the run function, ``(spec, context)`` to the run's metrics (JSON values), or
            a batch of runs at once (:func:`~stlreward.experiments.batches.in_batches`). Defined
            at the top level of an importable module: worker processes import it by name.
        report: ``(folder, config, command)`` to the path of the report it writes there, once
            every run has finished (``command``: the command line that ran it, or "").
        metrics: the results tables' columns, keys of the runs' metrics.
        panels: the learning figures' evaluation panels: a column of each run's ``eval.csv``
            and its title.
        training: the learning figures' first panel, from each run's training log.
        reads: whether runs of an arm read a setting (a dotted path of the config, e.g.
            ``"shaping.partial_length"``). A sweep runs an arm once for all the cells that
            differ only in settings it does not read.
        known_arms: the arm names its run function knows; a config naming another (a typo in
            ``--arms`` or a sweep file) is refused before any run. None: the arms of its
            config's defaults.
    """

    name: str
    config_class: type[C]
    train: RunFunction | BatchFunction
    report: Callable[[Path, C, str], Path]
    metrics: Sequence[Metric]
    panels: Sequence[tuple[str, str]]
    training: TrainingCurve = EPISODE_LENGTH
    reads: Callable[[str, str], bool] = reads_every_setting
    known_arms: Sequence[str] | None = None

    def __post_init__(self) -> None:
        if not self.name or ":" in self.name:
            raise ConfigError(
                f"a case study's name is a word without ':' (that marks a module path), "
                f"received {self.name!r}"
            )

    def run_specs(self, config: C) -> list[RunSpec]:
        """One run per arm and seed (see :func:`stlreward.experiments.arms.run_specs`).

        Raises:
            ConfigError: the config names an arm the case study does not know.
        """
        known = self.known_arms
        if known is None:
            known = getattr(self.config_class(), "arms", None)
        if known is not None:
            unknown = [arm for arm in config.arms if arm not in known]
            if unknown:
                raise ConfigError(
                    f"case study {self.name!r} has no arm {unknown[0]!r}; known: {', '.join(known)}"
                )
        return arms.run_specs(self.name, config)

    def canonical_params(self, params: Mapping[str, Any]) -> dict[str, Any]:
        """A run's params resolved through the config class: every setting present, at its
        default where the params leave it out (those of a run made before the setting existed).

        Raises:
            ConfigError: a setting the config class does not have (removed or renamed since).
        """
        return arms.canonical_params(self.config_class, params)

    def run_experiment(
        self, config: C, out: str | Path, command: str = "", quiet: bool = False
    ) -> Path:
        """Run (or resume) every arm × seed into ``out``, then write the report there.

        Saves the config as ``out/config.json`` first; each run goes into ``out/<run_id>/``
        (:func:`~stlreward.experiments.runner.run_all`, ``config.workers`` at once).

        Returns:
            The report's path.
        """
        root = Path(out)
        root.mkdir(parents=True, exist_ok=True)
        write_json_atomic(root / "config.json", to_mapping(config))
        run_all(
            self.run_specs(config),
            self.train,
            root,
            workers=config.workers,
            quiet=quiet,
            canonical=self.canonical_params,
        )
        return self.report(root, config, command)


def register(case: CaseStudy[C]) -> CaseStudy[C]:
    """Add ``case`` to the registry under its name; return it.

    Register before calling :func:`stlreward.cli.main.main` to make it a choice of
    ``stlreward experiment`` and a name sweep files may use.

    Raises:
        ConfigError: the name is a built-in case study's or another registered one's.
    """
    if case.name in BUILT_IN or _REGISTERED.get(case.name, case) is not case:
        raise ConfigError(f"a case study named {case.name!r} exists already; choose another name")
    _REGISTERED[case.name] = case
    return case


def names() -> list[str]:
    """The case studies' names: the built-in ones, then the registered ones (importing none)."""
    return [*BUILT_IN, *_REGISTERED]


def get(name: str) -> CaseStudy[Any]:
    """The case study ``name``: built-in, registered, or ``"package.module:NAME"``.

    The last form imports the module and takes its ``CaseStudy`` value ``NAME``, so that any
    process (a worker, a later ``stlreward summary``) finds it without registering it.

    Raises:
        ConfigError: no such case study, module or value.
    """
    if name in BUILT_IN:
        return _case_at(BUILT_IN[name], "CASE_STUDY", name)
    if name in _REGISTERED:
        return _REGISTERED[name]
    module_name, _, attribute = name.partition(":")
    if not attribute:
        raise ConfigError(
            f"unknown experiment {name!r}; known: {', '.join(names())}, or "
            "'package.module:NAME' of a CaseStudy"
        )
    return _case_at(module_name, attribute, name)


def _imported(module_name: str) -> Any:
    """The module, found on ``sys.path`` or, as ``python -m`` would, in the current directory.

    The ``stlreward`` console script does not put the current directory on the path, so
    ``experiment = "mystudy:CASE_STUDY"`` next to ``mystudy.py`` would need PYTHONPATH; worker
    processes start in the same directory, so they find it the same way.
    """
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        here = os.getcwd()
        top = module_name.partition(".")[0]
        if error.name != top or here in sys.path or "" in sys.path:
            raise
        sys.path.append(here)
        return importlib.import_module(module_name)


def _case_at(module_name: str, attribute: str, name: str) -> CaseStudy[Any]:
    try:
        module = _imported(module_name)
    except ModuleNotFoundError as error:
        if error.name is None or not f"{module_name}.".startswith(f"{error.name}."):
            raise  # the module exists; one of its own imports is missing
        raise ConfigError(
            f"experiment {name!r}: no module {module_name!r} on the path or in the current "
            f"directory ({os.getcwd()})"
        ) from error
    case = getattr(module, attribute, None)
    if not isinstance(case, CaseStudy):
        raise ConfigError(f"experiment {name!r}: {module_name} has no CaseStudy {attribute}")
    return case
