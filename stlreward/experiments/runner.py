"""Run many training runs (arms × seeds × settings), in parallel processes, resumably.

Every run is a :class:`RunSpec` and gets a folder of its own under the experiment's folder. A run
is finished when its ``result.json`` exists; that file is written last and atomically (write a
temporary file, then rename), so a run killed midway leaves no result and is redone from scratch
the next time, and a finished run is never redone or duplicated. A run that raises is recorded
in ``failed.json`` with its traceback and does not stop the others; the next start retries it.

A run function may train several runs at once (:func:`in_batches`: the vectorised learners
train every seed of an arm in one process): the runner then hands it each group of unfinished
runs that differ only in their seed, and writes each run's ``result.json`` when the group ends
(an interrupted group is redone whole, unless its function saves a :class:`BatchCheckpoint`:
then the group continues from its last checkpoint; finished runs are kept).

Where the runs execute is a :class:`Backend`: :class:`LocalBackend` (the default) runs them in
this process or in parallel worker processes on this machine; ``backends.RayBackend`` runs them
as Ray tasks, locally or on a cluster. Every backend leaves the same folders.

Example:
    >>> import tempfile
    >>> from stlreward.experiments.records import RunSpec
    >>> from stlreward.experiments.runner import run_all
    >>> def train(spec, context):
    ...     return {"score": spec.seed * spec.params["scale"]}
    >>> specs = [RunSpec("demo", "arm", seed, {"scale": 10}) for seed in range(3)]
    >>> out = tempfile.mkdtemp()
    >>> records = run_all(specs, train, out, quiet=True)
    >>> sorted(record["result"]["score"] for record in records)
    [0, 10, 20]
    >>> len(run_all(specs, train, out, quiet=True))  # finished runs are not redone
    3
"""

from __future__ import annotations

import json
import shutil
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

from stlreward.experiments.backends import Backend, LocalBackend
from stlreward.experiments.checkpoint import Canonical, holds_checkpoint, resolved_params
from stlreward.experiments.records import (
    FAILED_FILE,
    RESULT_FILE,
    BatchFunction,
    CorruptRecordError,
    ExperimentError,
    RunFunction,
    RunLog,
    RunSpec,
    load_record,
)

__all__ = [
    "Canonical",
    "run_all",
]

_UNSET = object()


def _resolved(canonical: Canonical, params: Mapping[str, Any], run_dir: Path) -> Any:
    try:
        return resolved_params(canonical, params)
    except Exception as error:  # noqa: BLE001  (a setting removed or renamed since)
        raise ExperimentError(
            f"{run_dir} holds a finished run whose settings this version cannot read ({error}); "
            "use another output folder or remove it"
        ) from error


def _difference(there: Any, now: Any, path: str = "") -> tuple[str, str, str] | None:
    """The first setting where two runs' specs (JSON values) differ: its dotted path (a key of
    the params, or of the spec itself, such as ``arm``) and its value in each, as JSON text."""
    if isinstance(there, dict) and isinstance(now, dict):
        for key in sorted(set(there) | set(now)):
            found = _difference(there.get(key, _UNSET), now.get(key, _UNSET), f"{path}{key}.")
            if found is not None:
                return found
        return None
    if there == now:
        return None

    def shown(value: Any) -> str:
        return "not set" if value is _UNSET else json.dumps(value)

    return path.removesuffix(".").removeprefix("params."), shown(there), shown(now)


def _prepare(
    specs: Sequence[RunSpec], out: Path, canonical: Canonical | None = None
) -> tuple[list[dict[str, Any]], list[RunSpec], int]:
    """Split specs into finished records and runs to do; clear leftovers of unfinished runs,
    but for those a checkpoint of their batch continues (their count is the third value)."""
    ids = [spec.run_id for spec in specs]
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        raise ExperimentError(f"two runs share the folder name {duplicates[0]!r}")
    finished, todo, resuming = [], [], 0
    for spec in specs:
        run_dir = out / spec.run_id
        try:
            record = load_record(run_dir, with_params=True)
        except CorruptRecordError as error:  # data, not a verdict: run it again
            print(f"stlreward: {error}; running it again", file=sys.stderr)
            (run_dir / RESULT_FILE).unlink()
            record = None
        if record is not None:
            old, new = record["spec"], spec.to_json()
            if canonical is not None:  # a setting added since, at its default, is no change
                old = {**old, "params": _resolved(canonical, old["params"], run_dir)}
                new = {**new, "params": resolved_params(canonical, new["params"])}
            difference = _difference(old, new)
            if difference is not None:
                key, there, now = difference
                raise ExperimentError(
                    f"{run_dir} holds a finished run with other settings: {key} is {there} "
                    f"there and {now} now; use another output folder or remove it"
                )
            finished.append(record)
            continue
        if holds_checkpoint(run_dir, spec, canonical):
            (run_dir / FAILED_FILE).unlink(missing_ok=True)  # its batch continues from there
            resuming += 1
        else:
            if run_dir.exists():
                shutil.rmtree(run_dir)  # an unfinished or failed attempt: start it afresh
            run_dir.mkdir(parents=True)
        todo.append(spec)
    return finished, todo, resuming


def run_all(
    specs: Iterable[RunSpec],
    function: str | RunFunction | BatchFunction,
    out: str | Path,
    *,
    workers: int = 1,
    backend: Backend | None = None,
    quiet: bool = False,
    stream: TextIO | None = None,
    canonical: Canonical | None = None,
) -> list[dict[str, Any]]:
    """Run every spec not finished yet; return the records of all finished runs.

    Args:
        specs: the runs of the experiment.
        function: the run function, ``"module:function"`` (importable in worker processes) or
            a callable (used as is with ``workers=1``). It gets ``(spec, context)`` and returns
            the run's result metrics as JSON values; or, marked with :func:`in_batches`,
            ``(specs, contexts)`` of a batch of runs and returns their results.
        out: the experiment's folder; each run gets ``out/<run_id>/``.
        workers: parallel processes (each with one torch thread) of the default backend,
            ``LocalBackend(workers)``; 1 runs in this process.
        backend: where the runs execute, if not on this machine (e.g. ``RayBackend``).
        quiet: print nothing.
        stream: where progress goes (default standard error).
        canonical: resolves params before a finished run's (or a checkpoint's, see
            :func:`~stlreward.experiments.checkpoint.holds_checkpoint`) are compared with a
            spec's, so that a setting added to the config since (at its default) or retired
            since (at its inert value) does not count as other settings.

    Returns:
        One record per finished run (``spec``, ``result``, ``elapsed_s``); failed runs are left
        out and reported.

    Raises:
        ExperimentError: the folder holds finished runs made with other settings.
        KeyboardInterrupt: on Ctrl-C, after stopping the runs; finished runs are kept.
    """
    specs = list(specs)
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    finished, todo, resuming = _prepare(specs, root, canonical)
    log = RunLog(len(specs), len(finished), quiet, stream or sys.stderr)
    if not todo:
        log.line(f"all {len(specs)} runs already finished in {root}")
        return finished
    backend = backend if backend is not None else LocalBackend(workers)
    where = f", {resuming} of them from a checkpoint" if resuming else ""
    log.line(f"{len(todo)} of {len(specs)} runs to do in {root} ({backend}){where}")
    runs = backend.execute(function, todo, root, log)
    try:
        for spec, record in runs:
            finished += log.finished(spec, record)
    except KeyboardInterrupt:
        log.line("interrupted: runs stopped; finished runs are kept, run again to resume")
        raise
    finally:
        runs.close()
    return finished
