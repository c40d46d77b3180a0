"""A run and its record: what a run is (:class:`RunSpec`), what it gets (:class:`RunContext`),
and the files that tell how it ended.

A run is finished when its ``result.json`` exists; that file is written last and atomically
(write a temporary file, then rename), so a run killed midway leaves no result and is redone from
scratch the next time. A run that raised is recorded in ``failed.json`` with its traceback.
Run folders are data: :func:`load_record` checks a record is one the runner wrote.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TextIO

from stlreward.errors import STLError

__all__ = [
    "BatchFunction",
    "CorruptRecordError",
    "ExperimentError",
    "FAILED_FILE",
    "NoRunsError",
    "RESULT_FILE",
    "Record",
    "RunContext",
    "RunFunction",
    "RunLog",
    "RunSpec",
    "STATUS_FILE",
    "failure_record",
    "load_record",
    "save_record",
    "write_json_atomic",
    "write_text_atomic",
]

RESULT_FILE = "result.json"
FAILED_FILE = "failed.json"
STATUS_FILE = "status.json"


class ExperimentError(STLError, RuntimeError):
    """An experiment cannot run as asked (e.g. its folder holds runs of other settings)."""


class NoRunsError(ExperimentError, FileNotFoundError):
    """A folder to report on holds no finished run (a ``FileNotFoundError`` too)."""


@dataclass(frozen=True)
class RunSpec:
    """One training run: everything needed to reproduce it.

    Attributes:
        experiment: the experiment's name, e.g. ``"cartpole"``.
        arm: the reward arm, e.g. ``"vanilla"`` or ``"bhnr"``.
        seed: the run's seed.
        params: the full resolved settings of the run (JSON values), saved with its results.
        tag: extra words for the run's folder name, distinguishing cells of a sweep.
    """

    experiment: str
    arm: str
    seed: int
    params: Mapping[str, Any] = field(default_factory=dict)
    tag: str = ""

    @property
    def run_id(self) -> str:
        """The run's folder name: ``{arm}[__{tag}]__seed{seed}``."""
        middle = f"__{self.tag}" if self.tag else ""
        return f"{self.arm}{middle}__seed{self.seed}"

    def to_json(self) -> dict[str, Any]:
        """The spec as JSON values (the params go through a JSON round trip)."""
        data = asdict(self)
        data["params"] = json.loads(json.dumps(dict(self.params)))
        return data


class RunContext:
    """What a run function gets besides its spec: its folder and a way to report progress."""

    def __init__(self, spec: RunSpec, directory: Path) -> None:
        self.spec = spec
        self.dir = directory
        self._last_report = 0.0

    def progress(self, done: int, total: int, **metrics: float) -> None:
        """Record how far the run is (shown by the driver); cheap to call often."""
        now = time.monotonic()
        # every 5 s: a batch of 40 runs writes 8 small files a second, not 20
        if now - self._last_report < 5.0 and done < total:
            return
        self._last_report = now
        status = {"done": done, "total": total, **metrics}
        write_json_atomic(self.dir / STATUS_FILE, status, durable=False)


RunFunction = Callable[[RunSpec, RunContext], Mapping[str, Any]]
"""Trains one run: ``(spec, context)`` to its result metrics (JSON values)."""
BatchFunction = Callable[[Sequence[RunSpec], Sequence[RunContext]], Sequence[Mapping[str, Any]]]
"""Trains several runs at once: their specs and contexts to their results, in order."""
Record = dict[str, Any]
"""A run's record: ``spec`` and ``result`` (with ``elapsed_s``, ``finished_at``) if it finished,
``spec``, ``error`` and ``traceback`` if it failed. ``elapsed_s`` is the wall time of the attempt
that finished the batch, shared by its runs; a run resumed from a checkpoint spent more in
earlier attempts (a study's own timing, such as the quadrotor's ``train_steps_per_s``, sums
them)."""


def write_text_atomic(path: Path, text: str, durable: bool = True) -> None:
    """Write text so that readers see the old file or the new one, never half of one.

    ``durable`` also syncs the file to disk before it replaces the old one (results, configs).
    Logs and progress rewritten every few seconds skip that: a sync costs milliseconds, and a
    batch of 40 runs reports often.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as handle:
        handle.write(text)
        if durable:
            handle.flush()
            os.fsync(handle.fileno())
    os.replace(tmp, path)


def write_json_atomic(path: Path, data: Any, durable: bool = True) -> None:
    """Write JSON atomically (:func:`write_text_atomic`)."""
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=True), durable)


def failure_record(spec: RunSpec, error: str, trace: str) -> Record:
    """The record of a run that failed with ``error`` (one line) and its traceback."""
    return {"spec": spec.to_json(), "error": error, "traceback": trace}


def save_record(run_dir: Path, record: Mapping[str, Any]) -> None:
    """Write a record atomically: ``result.json`` if the run finished, else ``failed.json``.

    Call it after everything else of the run is in its folder: ``result.json`` marks the run
    finished.
    """
    write_json_atomic(run_dir / (FAILED_FILE if "error" in record else RESULT_FILE), record)


class CorruptRecordError(ExperimentError):
    """A run folder's ``result.json`` is not a record the runner wrote (truncated, empty, edited):
    the message names the file. The runner redoes such a run; reports refuse it."""


def load_record(run_dir: Path, *, with_params: bool = False) -> dict[str, Any] | None:
    """The finished record of a run folder, or None if the run is not finished.

    Run folders are data: the record is checked to be what :func:`save_record` writes (an
    object with a ``spec`` of an arm and a seed, and a ``result`` object; with
    ``with_params``, as resuming needs, the spec's params too).

    Raises:
        CorruptRecordError: the file is not such a record (naming the file and what is wrong).
    """
    path = run_dir / RESULT_FILE
    try:
        with open(path, "rb") as handle:
            record: Any = json.loads(handle.read().decode("utf-8"))
    except FileNotFoundError:
        return None
    except (ValueError, UnicodeDecodeError) as error:  # JSONDecodeError is a ValueError
        raise CorruptRecordError(f"{path} is not valid JSON ({error})") from None
    problem = _record_problem(record, with_params)
    if problem:
        raise CorruptRecordError(f"{path} is not a run's record: {problem}")
    return dict(record)


def _record_problem(record: Any, with_params: bool) -> str:
    """What makes ``record`` other than a finished run's record ("" if nothing)."""
    if not isinstance(record, dict):
        return f"an object was expected, it holds {type(record).__name__}"
    spec, result = record.get("spec"), record.get("result")
    if not isinstance(spec, dict):
        return "no 'spec' object"
    if not isinstance(spec.get("arm"), str):
        return "its spec lacks an arm name"
    if (with_params or "params" in spec) and not isinstance(spec.get("params"), dict):
        return "its spec lacks the run's params"
    seed = spec.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        return f"its spec's seed is {seed!r}, not an integer"
    if not isinstance(result, dict):
        return f"its 'result' is {result!r}, not an object of metrics"
    return ""


class RunLog:
    """Progress lines: one per started/finished run, and a status line while waiting."""

    def __init__(self, total: int, finished: int, quiet: bool, stream: TextIO) -> None:
        self.total, self.count, self.quiet, self.stream = total, finished, quiet, stream

    def line(self, text: str) -> None:
        """Print one line (unless quiet)."""
        if not self.quiet:
            print(text, file=self.stream, flush=True)

    def started(self, spec: RunSpec) -> None:
        """A run starts."""
        self.line(f"  start {spec.run_id}")

    def finished(self, spec: RunSpec, record: Mapping[str, Any]) -> list[dict[str, Any]]:
        """A run ended: report it; return ``[record]`` if it finished, ``[]`` if it failed."""
        if "error" in record:
            self.line(f"  FAILED {spec.run_id}: {record['error']} (see its {FAILED_FILE})")
            return []
        self.count += 1
        self.line(f"[{self.count}/{self.total}] {spec.run_id} done in {record['elapsed_s']:.0f} s")
        return [dict(record)]

    def status(self, root: Path, running: Iterable[RunSpec]) -> None:
        """How far the running runs are, from the status files in their folders; the runs of
        one arm and cell (a vectorised batch) share one entry, at the step of the slowest."""
        groups: dict[tuple[str, str, int], list[tuple[int, int]]] = {}
        for spec in running:
            try:
                with open(root / spec.run_id / STATUS_FILE) as handle:
                    status = json.load(handle)
                key = (spec.arm, spec.tag, int(status["total"]))
                groups.setdefault(key, []).append((spec.seed, int(status["done"])))
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                continue
        parts = []
        for (arm, tag, total), runs in groups.items():
            name = RunSpec("", arm, runs[0][0], tag=tag).run_id
            if len(runs) > 1:
                name += f" (+{len(runs) - 1} seeds)"
            parts.append(f"{name} {min(done for _, done in runs)}/{total}")
        if parts:
            self.line("  running: " + ", ".join(parts))
