"""Sweeps: a case study's arms × seeds in every cell of a grid of settings, and their summary.

The parts, by job:

* :mod:`~stlreward.experiments.sweep_config`: the sweep file (:func:`load_sweep`,
  :func:`sweep_from_mapping`), its cells and their runs (:class:`Sweep`);
* this module: running them (:func:`run_sweep`);
* :mod:`~stlreward.experiments.summary`: the summary of a sweep folder (:func:`summarize`).

The runs' folders and resumption are the runner's: a sweep started again runs only what is
missing, on either backend. The names used with sweeps are importable from here.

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

from pathlib import Path

from stlreward.experiments.backends import Backend
from stlreward.experiments.records import Record, write_json_atomic
from stlreward.experiments.runner import run_all
from stlreward.experiments.summary import SUMMARY_FILE, summarize
from stlreward.experiments.sweep_config import (
    SWEEP_FILE,
    Cell,
    Sweep,
    SweepSettings,
    load_sweep,
    sweep_from_mapping,
)

__all__ = [
    "SUMMARY_FILE",
    "SWEEP_FILE",
    "Cell",
    "Sweep",
    "SweepSettings",
    "load_sweep",
    "run_sweep",
    "summarize",
    "sweep_from_mapping",
]


def run_sweep(
    sweep: Sweep, out: str | Path, *, backend: Backend | None = None, quiet: bool = False
) -> list[Record]:
    """Run (or resume) every run of the sweep into ``out``; return the finished runs' records.

    Writes ``out/sweep.json`` (the resolved sweep, for :func:`summarize`) first, then each run
    into ``out/<run_id>/``, as :func:`~stlreward.experiments.runner.run_all` does; a run that
    cells share (:meth:`Sweep.cell_specs`) runs once.

    Args:
        backend: where the runs execute (default: ``sweep.backend()``, local processes).

    Raises:
        ExperimentError: ``out`` holds a finished run of the same name with other settings
            (the message names the first setting that differs).
    """
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    write_json_atomic(root / SWEEP_FILE, sweep.to_json())
    return run_all(
        sweep.run_specs(),
        sweep.case.train,
        root,
        backend=backend if backend is not None else sweep.backend(),
        quiet=quiet,
        canonical=sweep.case.canonical_params,
    )
