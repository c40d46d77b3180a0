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
    >>> from stlreward.experiments.runner import RunSpec, run_all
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

import abc
import concurrent.futures as futures
import contextlib
import importlib
import json
import multiprocessing
import os
import pickle
import shutil
import sys
import threading
import time
import traceback
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TextIO

from stlreward.errors import STLError

__all__ = [
    "CorruptRecordError",
    "Backend",
    "BatchCheckpoint",
    "ExperimentError",
    "LocalBackend",
    "RunContext",
    "RunLog",
    "RunSpec",
    "attempt_runs",
    "failure_record",
    "in_batches",
    "limit_threads",
    "one_torch_thread",
    "run_all",
    "save_record",
    "write_json_atomic",
    "write_text_atomic",
]

RESULT_FILE = "result.json"
FAILED_FILE = "failed.json"
STATUS_FILE = "status.json"
CHECKPOINT_FILE = "checkpoint.pkl"
CHECKPOINT_MARK = "checkpoint.json"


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
``spec``, ``error`` and ``traceback`` if it failed."""


def in_batches(
    together: Callable[[RunSpec], bool], across_arms: bool = False
) -> Callable[[BatchFunction], BatchFunction]:
    """Mark a run function as one that trains a batch of runs at once.

    The runner groups the unfinished runs for which ``together(spec)`` is true and that differ
    only in their seed (same experiment, arm, tag and params) into one call; with
    ``across_arms``, runs that differ in their arm too (a learner that trains agents on
    different rewards side by side). Every other run is a batch of one. The function gets
    ``(specs, contexts)`` and returns one result per spec.

    Example:
        >>> @in_batches(lambda spec: True)
        ... def train(specs, contexts):
        ...     return [{"seed": spec.seed} for spec in specs]
        >>> train.together(RunSpec("demo", "arm", 0))
        True
    """

    def mark(function: BatchFunction) -> BatchFunction:
        function.together = together  # type: ignore[attr-defined]
        function.across_arms = across_arms  # type: ignore[attr-defined]
        return function

    return mark


def group_runs(
    function: str | RunFunction | BatchFunction, todo: Sequence[RunSpec], parallel: int = 1
) -> list[list[RunSpec]]:
    """The batches in which ``function`` trains ``todo``: one run each unless :func:`in_batches`.

    Args:
        function: the run function (or its ``"module:name"``).
        todo: the runs to do.
        parallel: how many batches can run at once. Where there are fewer batches than this,
            a function that batches across arms has each batch's arms dealt round-robin into
            up to ``parallel`` batches (a whole arm each), and then any batch function has
            its batches' seeds dealt so (a whole seed each), so that no worker idles: an
            agent's run does not depend on the agents that share its batch.
    """
    resolved = _resolve(function)
    together = getattr(resolved, "together", None)
    if together is None:
        return [[spec] for spec in todo]
    across = getattr(resolved, "across_arms", False)
    groups: dict[str, list[RunSpec]] = {}
    for spec in todo:
        fields = {**spec.to_json(), "seed": None, **({"arm": None} if across else {})}
        key = json.dumps(fields, sort_keys=True)
        groups.setdefault(key if together(spec) else spec.run_id, []).append(spec)
    batches = list(groups.values())
    if across:
        batches = _deal(batches, lambda spec: spec.arm, parallel)
    return _deal(batches, lambda spec: spec.seed, parallel)


def _deal(
    batches: list[list[RunSpec]], key: Callable[[RunSpec], object], parallel: int
) -> list[list[RunSpec]]:
    """Where there are fewer than ``parallel`` batches, each split into up to ``parallel //
    len(batches)`` batches, its values of ``key`` dealt round-robin (a whole value each)."""
    if len(batches) >= parallel:
        return batches
    dealt = []
    for batch in batches:
        values = list(dict.fromkeys(key(spec) for spec in batch))
        parts = min(len(values), max(1, parallel // len(batches)))
        for part in range(parts):
            chosen = set(values[part::parts])
            dealt.append([spec for spec in batch if key(spec) in chosen])
    return dealt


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


class BatchCheckpoint:
    """A batch's training state, saved now and then, so that a batch killed midway continues.

    The state (any picklable object: learner, environments, logs kept in memory) goes to
    ``checkpoint.pkl`` in the batch's first run folder, written atomically; every run folder of
    the batch gets ``checkpoint.json`` with its spec, which tells the runner to keep the folder
    of that unfinished run rather than clear it. :meth:`load` returns the state only to the same
    batch (the same runs with the same settings); any other batch starts afresh, its folders
    cleared. A checkpoint is state the run function itself wrote: load it from trusted folders
    only (pickle runs code).

    Args:
        contexts: the batch's runs, in order.
        every_s: :meth:`due` is true once this many seconds passed since the last save (or
            since the checkpoint was made).

    Example:
        >>> import tempfile
        >>> folder = Path(tempfile.mkdtemp())
        >>> contexts = [RunContext(RunSpec("demo", "arm", 0), folder)]
        >>> BatchCheckpoint(contexts).load() is None   # nothing saved yet
        True
        >>> BatchCheckpoint(contexts).save({"step": 10})
        >>> BatchCheckpoint(contexts).load()
        {'step': 10}
    """

    def __init__(self, contexts: Sequence[RunContext], every_s: float = 300.0) -> None:
        if not contexts:
            raise ExperimentError("a BatchCheckpoint needs the batch's runs")
        self.contexts, self.every_s = list(contexts), float(every_s)
        self.path = self.contexts[0].dir / CHECKPOINT_FILE
        self._members = [context.spec.to_json() for context in self.contexts]
        self._last = time.monotonic()

    def load(self) -> Any | None:
        """The state saved by this batch, or None; with None, the run folders are emptied of
        any earlier attempt's files (as the runner clears a run it redoes)."""
        try:
            with open(self.path, "rb") as handle:
                saved = pickle.load(handle)
        except FileNotFoundError:
            saved = None
        if saved is not None and saved["members"] == self._members:
            return saved["state"]
        for context in self.contexts:
            if context.dir.exists():
                shutil.rmtree(context.dir)
            context.dir.mkdir(parents=True)
        return None

    def due(self) -> bool:
        """Whether ``every_s`` seconds have passed since the last save."""
        return time.monotonic() - self._last >= self.every_s

    def save(self, state: Any) -> None:
        """Write ``state`` atomically (and durably) for :meth:`load`."""
        for context, member in zip(self.contexts, self._members, strict=True):
            mark = context.dir / CHECKPOINT_MARK
            if not mark.exists():
                write_json_atomic(mark, member)
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as handle:
            pickle.dump({"members": self._members, "state": state}, handle, protocol=5)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, self.path)
        self._last = time.monotonic()

    def remove(self) -> None:
        """Delete the checkpoint (call it once the batch's results are in hand), with any
        half-written one of an attempt killed while saving."""
        for context in self.contexts:
            (context.dir / CHECKPOINT_MARK).unlink(missing_ok=True)
        self.path.unlink(missing_ok=True)
        for partial in self.path.parent.glob(f".{self.path.name}.*.tmp"):
            partial.unlink(missing_ok=True)


def _holds_checkpoint(run_dir: Path, spec: RunSpec) -> bool:
    """Whether an unfinished run's folder belongs to a checkpoint of this very run."""
    try:
        with open(run_dir / CHECKPOINT_MARK) as handle:
            return bool(json.load(handle) == spec.to_json())
    except (FileNotFoundError, json.JSONDecodeError):
        return False


def _resolve(function: str | RunFunction | BatchFunction) -> Any:
    if callable(function):
        return function
    module, _, name = function.partition(":")
    return getattr(importlib.import_module(module), name)


def _watch_parent(parent: int) -> None:
    """Exit this worker if the driver dies, so no orphan writes into a resumed experiment."""
    while True:
        time.sleep(1.0)
        if os.getppid() != parent:
            os._exit(1)


def limit_threads(count: int) -> None:
    """Let torch (and OpenMP) in this process use ``count`` threads."""
    # Runs in parallel each get their own cores: torch's default of one thread per core makes
    # two busy processes several times slower than one thread each (measured on cart-pole).
    os.environ["OMP_NUM_THREADS"] = str(count)
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(count)


@contextlib.contextmanager
def one_torch_thread() -> Iterator[None]:
    """torch in this process on one thread for the block, as in a pool worker
    (:func:`limit_threads`), then back to what it was."""
    try:
        import torch
    except ImportError:
        yield
        return
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def _worker_init(parent: int) -> None:
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    limit_threads(1)


def failure_record(spec: RunSpec, error: str, trace: str) -> Record:
    """The record of a run that failed with ``error`` (one line) and its traceback."""
    return {"spec": spec.to_json(), "error": error, "traceback": trace}


def attempt_runs(
    function: str | RunFunction | BatchFunction, specs: Sequence[RunSpec], run_dirs: Sequence[Path]
) -> list[Record]:
    """Run a batch of specs (one unless ``function`` is :func:`in_batches`), each in its folder;
    return their records and write no record file.

    An exception of the run function gives failure records rather than propagating: a failed
    run does not stop the others. A batch's runs share its elapsed time.
    """
    start = time.time()
    resolved = _resolve(function)
    contexts = [RunContext(spec, run_dir) for spec, run_dir in zip(specs, run_dirs, strict=True)]
    try:
        if hasattr(resolved, "together"):
            results = [dict(result) for result in resolved(list(specs), contexts)]
        else:
            results = [
                dict(resolved(spec, context)) for spec, context in zip(specs, contexts, strict=True)
            ]
        if len(results) != len(specs):
            raise ExperimentError(f"{len(specs)} runs gave {len(results)} results")
    except Exception as error:
        trace = traceback.format_exc()
        return [failure_record(spec, f"{type(error).__name__}: {error}", trace) for spec in specs]
    elapsed, finished = round(time.time() - start, 3), time.strftime("%Y-%m-%dT%H:%M:%S%z")
    return [
        {"spec": spec.to_json(), "result": result, "elapsed_s": elapsed, "finished_at": finished}
        for spec, result in zip(specs, results, strict=True)
    ]


def save_record(run_dir: Path, record: Mapping[str, Any]) -> None:
    """Write a record atomically: ``result.json`` if the run finished, else ``failed.json``.

    Call it after everything else of the run is in its folder: ``result.json`` marks the run
    finished.
    """
    write_json_atomic(run_dir / (FAILED_FILE if "error" in record else RESULT_FILE), record)


def _execute(
    function: str | RunFunction | BatchFunction, specs: Sequence[RunSpec], directories: list[str]
) -> list[Record]:
    """Run a batch of specs in their folders; write each result.json (or failed.json)."""
    run_dirs = [Path(directory) for directory in directories]
    records = attempt_runs(function, specs, run_dirs)
    for run_dir, record in zip(run_dirs, records, strict=True):
        save_record(run_dir, record)
    return records


class CorruptRecordError(ExperimentError):
    """A run folder's ``result.json`` is not a record the runner wrote (truncated, empty, edited):
    the message names the file. The runner redoes such a run; reports refuse it."""


def load_record(run_dir: Path) -> dict[str, Any] | None:
    """The finished record of a run folder, or None if the run is not finished.

    Run folders are data: the record is checked to be what :func:`save_record` writes (an
    object with a ``spec`` of an arm, a seed and params, and a ``result`` object).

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
    problem = _record_problem(record)
    if problem:
        raise CorruptRecordError(f"{path} is not a run's record: {problem}")
    return dict(record)


def _record_problem(record: Any) -> str:
    """What makes ``record`` other than a finished run's record ("" if nothing)."""
    if not isinstance(record, dict):
        return f"an object was expected, it holds {type(record).__name__}"
    spec, result = record.get("spec"), record.get("result")
    if not isinstance(spec, dict):
        return "no 'spec' object"
    if not isinstance(spec.get("arm"), str) or not isinstance(spec.get("params"), dict):
        return "its spec lacks an arm name or params"
    seed = spec.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        return f"its spec's seed is {seed!r}, not an integer"
    if not isinstance(result, dict):
        return f"its 'result' is {result!r}, not an object of metrics"
    return ""


_UNSET = object()


def _resolved(canonical: Canonical, params: Mapping[str, Any], run_dir: Path) -> Any:
    try:
        return json.loads(json.dumps(canonical(params)))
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


Canonical = Callable[[Mapping[str, Any]], Mapping[str, Any]]
"""A run's params to their resolved form, defaults filled in (a case study's
:meth:`~stlreward.experiments.registry.CaseStudy.canonical_params`)."""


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
            record = load_record(run_dir)
        except CorruptRecordError as error:  # data, not a verdict: run it again
            print(f"stlreward: {error}; running it again", file=sys.stderr)
            (run_dir / RESULT_FILE).unlink()
            record = None
        if record is not None:
            old, new = record["spec"], spec.to_json()
            if canonical is not None:  # a setting added since, at its default, is no change
                old = {**old, "params": _resolved(canonical, old["params"], run_dir)}
                new = {**new, "params": json.loads(json.dumps(canonical(new["params"])))}
            difference = _difference(old, new)
            if difference is not None:
                key, there, now = difference
                raise ExperimentError(
                    f"{run_dir} holds a finished run with other settings: {key} is {there} "
                    f"there and {now} now; use another output folder or remove it"
                )
            finished.append(record)
            continue
        if _holds_checkpoint(run_dir, spec):
            (run_dir / FAILED_FILE).unlink(missing_ok=True)  # its batch continues from there
            resuming += 1
        else:
            if run_dir.exists():
                shutil.rmtree(run_dir)  # an unfinished or failed attempt: start it afresh
            run_dir.mkdir(parents=True)
        todo.append(spec)
    return finished, todo, resuming


class Backend(abc.ABC):
    """Where the runs of :func:`run_all` execute.

    :func:`run_all` decides which runs to do and creates their empty folders; a backend runs
    them and leaves each folder as a finished (``result.json``) or failed (``failed.json``) run,
    writing that record last with :func:`save_record`.
    """

    def __str__(self) -> str:
        return type(self).__name__

    @abc.abstractmethod
    def execute(
        self,
        function: str | RunFunction | BatchFunction,
        todo: Sequence[RunSpec],
        root: Path,
        log: RunLog,
    ) -> Generator[tuple[RunSpec, Record], None, None]:
        """Run every spec of ``todo`` in ``root/<run_id>``; yield each spec and record as it ends.

        Closing the generator early (Ctrl-C in the driver) stops the runs still going; their
        folders stay unfinished, to be cleared and redone by the next start.
        """


class LocalBackend(Backend):
    """Runs on this machine: in this process, or in ``workers`` spawned worker processes.

    Each worker process has one torch thread and exits if the driver dies, so that no orphan
    writes into the folder of a resumed experiment.
    """

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers

    def __str__(self) -> str:
        return f"{self.workers} worker(s)"

    def execute(
        self,
        function: str | RunFunction | BatchFunction,
        todo: Sequence[RunSpec],
        root: Path,
        log: RunLog,
    ) -> Generator[tuple[RunSpec, Record], None, None]:
        """Run the specs' batches here (one worker) or in a pool of worker processes."""
        batches = group_runs(function, todo, self.workers)
        folders = [[str(root / spec.run_id) for spec in batch] for batch in batches]
        if self.workers <= 1:
            # One thread, as each pool worker has: torch's default of one per core gave two
            # one-worker experiments side by side two busy threads each on 2 cores, and each
            # ran several times slower (measured on the quadrotor).
            with one_torch_thread():
                for batch, directories in zip(batches, folders, strict=True):
                    for spec in batch:
                        log.started(spec)
                    yield from zip(batch, _execute(function, batch, directories), strict=True)
            return
        if callable(function) and not isinstance(function, str):
            function = f"{function.__module__}:{function.__qualname__}"  # workers import it
        context = multiprocessing.get_context("spawn")  # no forked torch/BLAS state in workers
        pool = futures.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=context,
            initializer=_worker_init,
            initargs=(os.getpid(),),
        )
        try:
            pending = {
                pool.submit(_execute, function, batch, directories): batch
                for batch, directories in zip(batches, folders, strict=True)
            }
            while pending:
                done, _ = futures.wait(pending, timeout=30.0, return_when=futures.FIRST_COMPLETED)
                for future in done:
                    yield from zip(pending.pop(future), future.result(), strict=True)
                if not done:
                    log.status(root, [spec for batch in pending.values() for spec in batch])
        except BaseException:  # Ctrl-C, or the caller stopped early: leave no worker running
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()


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
        canonical: resolves params before a finished run's are compared with a spec's, so that
            a setting added to the config since (at its default) does not count as other
            settings.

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
