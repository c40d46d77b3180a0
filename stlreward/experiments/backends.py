"""Where an experiment's runs execute: :class:`LocalBackend` (this machine, in this process or in
worker processes) and :class:`RayBackend` (one Ray task per batch, locally or on a cluster).

Every backend leaves the same folders. The Ray backend needs the ``ray`` extra:
``pip install 'stlreward[ray]'``.

One task trains one batch of runs (a single run, unless the run function trains several at
once, see :func:`~stlreward.experiments.batches.in_batches`).
Results come back through Ray, not through a shared disk: a task runs its runs in a temporary
folder on whichever node Ray picked, then returns the record and every file the run wrote
(``episodes.csv``, ``eval.csv``, ``tb/``, …). The driver writes those files into the run's folder
and its ``result.json`` (or ``failed.json``) last and atomically, exactly as the local backend
leaves them. Only the driver ever writes into the experiment's folder, so a task still running
somewhere after its driver died cannot touch a resumed experiment.

Failures:

* a run function that raises gives a failed run (``failed.json`` with its traceback), as with
  the local backend; Ray does not retry it (it would raise again), the next start does;
* a task whose worker process or node dies (out of memory, a lost node) is retried by Ray up
  to ``max_retries`` times, then recorded as a failed run, and the others go on;
* Ctrl-C cancels the tasks still pending or running; their folders stay unfinished.

Example:
    >>> from stlreward.studies import cartpole
    >>> from stlreward.experiments.backends import RayBackend
    >>> from stlreward.experiments.runner import run_all
    >>> specs = cartpole.CASE_STUDY.run_specs(cartpole.CartPoleConfig(seeds=3))
    >>> backend = RayBackend(address="auto", num_cpus=1)  # doctest: +SKIP
    >>> run_all(specs, cartpole.train, "runs/cartpole", backend=backend)  # doctest: +SKIP
"""

from __future__ import annotations

import abc
import concurrent.futures as futures
import contextlib
import multiprocessing
import os
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Generator, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from stlreward.errors import DependencyNotInstalled
from stlreward.experiments.batches import group_runs, resolve_function
from stlreward.experiments.records import (
    BatchFunction,
    ExperimentError,
    Record,
    RunContext,
    RunFunction,
    RunLog,
    RunSpec,
    failure_record,
    save_record,
)

__all__ = [
    "Backend",
    "LocalBackend",
    "RayBackend",
    "attempt_runs",
    "limit_threads",
    "one_torch_thread",
]

Runs = Generator[tuple[RunSpec, Record], None, None]
"""Each run's spec and record, as the run ends."""
Function = str | RunFunction | BatchFunction
"""A run function, or its ``"module:name"``."""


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


def attempt_runs(
    function: Function, specs: Sequence[RunSpec], run_dirs: Sequence[Path]
) -> list[Record]:
    """Run a batch of specs (one unless ``function`` is :func:`in_batches`), each in its folder;
    return their records and write no record file.

    An exception of the run function gives failure records rather than propagating: a failed
    run does not stop the others. A batch's runs share its elapsed time.
    """
    start = time.time()
    resolved = resolve_function(function)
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


def _execute(function: Function, specs: Sequence[RunSpec], directories: list[str]) -> list[Record]:
    """Run a batch of specs in their folders; write each result.json (or failed.json)."""
    run_dirs = [Path(directory) for directory in directories]
    records = attempt_runs(function, specs, run_dirs)
    for run_dir, record in zip(run_dirs, records, strict=True):
        save_record(run_dir, record)
    return records


class Backend(abc.ABC):
    """Where the runs of :func:`run_all` execute.

    :func:`run_all` decides which runs to do and creates their empty folders; a backend runs
    them and leaves each folder as a finished (``result.json``) or failed (``failed.json``) run,
    writing that record last with :func:`save_record`. A backend says how many batches it runs
    at once (:meth:`parallel`) and runs the batches (:meth:`run_batches`); :meth:`execute` forms
    the batches (:func:`~stlreward.experiments.batches.group_runs`) for every backend alike.
    """

    def __str__(self) -> str:
        return type(self).__name__

    def execute(self, function: Function, todo: Sequence[RunSpec], root: Path, log: RunLog) -> Runs:
        """Run every spec of ``todo`` in ``root/<run_id>``; yield each spec and record as it ends.

        Closing the generator early (Ctrl-C in the driver) stops the runs still going; their
        folders stay unfinished, to be cleared and redone by the next start.
        """
        batches = group_runs(function, todo, self.parallel(todo))
        yield from self.run_batches(function, batches, root, log)

    def parallel(self, todo: Sequence[RunSpec]) -> int:
        """How many batches of ``todo`` can run at once (``group_runs``'s ``parallel``)."""
        return 1

    @abc.abstractmethod
    def run_batches(
        self, function: Function, batches: Sequence[Sequence[RunSpec]], root: Path, log: RunLog
    ) -> Runs:
        """Run each batch of specs in ``root/<run_id>``; yield each spec and record as it ends
        (closing the generator stops the runs still going, as :meth:`execute` says)."""


def _as_they_end(
    pending: dict[Any, Sequence[RunSpec]],
    wait: Callable[[list[Any]], Iterable[Any]],
    records: Callable[[Any, Sequence[RunSpec]], Sequence[Record]],
    idle: Callable[[list[RunSpec]], None] = lambda running: None,
) -> Runs:
    """The runs of the batches in ``pending`` (a handle of each, to its specs) as they end.

    ``wait`` returns the handles of batches that ended, or none after a while (then ``idle``
    gets the runs still going); ``records`` gives an ended batch's records. The handles still
    pending stay in ``pending``, for the caller to stop when the generator is closed early.
    """
    while pending:
        ended = list(wait(list(pending)))
        for handle in ended:
            batch = pending.pop(handle)
            yield from zip(batch, records(handle, batch), strict=True)
        if not ended:
            idle([spec for batch in pending.values() for spec in batch])


class LocalBackend(Backend):
    """Runs on this machine: in this process, or in ``workers`` spawned worker processes.

    Each worker process has one torch thread and exits if the driver dies, so that no orphan
    writes into the folder of a resumed experiment.
    """

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers

    def __str__(self) -> str:
        return f"{self.workers} worker(s)"

    def parallel(self, todo: Sequence[RunSpec]) -> int:
        """As many batches as workers."""
        return self.workers

    def run_batches(
        self, function: Function, batches: Sequence[Sequence[RunSpec]], root: Path, log: RunLog
    ) -> Runs:
        """Run the batches here (one worker) or in a pool of worker processes."""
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
            pending: dict[Any, Sequence[RunSpec]] = {
                pool.submit(_execute, function, batch, directories): batch
                for batch, directories in zip(batches, folders, strict=True)
            }
            yield from _as_they_end(
                pending,
                lambda waiting: futures.wait(
                    waiting, timeout=30.0, return_when=futures.FIRST_COMPLETED
                )[0],
                lambda future, batch: future.result(),
                lambda running: log.status(root, running),
            )
        except BaseException:  # Ctrl-C, or the caller stopped early: leave no worker running
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()


def _import_ray() -> ModuleType:
    try:
        import ray
    except ImportError as error:
        raise DependencyNotInstalled(
            "the Ray backend needs Ray: pip install 'stlreward[ray]'"
        ) from error
    return ray


def _run_task(
    function: Function, specs: Sequence[RunSpec], threads: int
) -> list[tuple[Record, dict[str, bytes]]]:
    """The body of a batch's Ray task: per run, the record and the files of its folder by path."""
    limit_threads(threads)
    with tempfile.TemporaryDirectory(prefix=f"stlreward-{specs[0].run_id}-") as directory:
        run_dirs = [Path(directory) / spec.run_id for spec in specs]
        for run_dir in run_dirs:
            run_dir.mkdir()
        records = attempt_runs(function, specs, run_dirs)
        return [
            (
                record,
                {
                    path.relative_to(run_dir).as_posix(): path.read_bytes()
                    for path in sorted(run_dir.rglob("*"))
                    if path.is_file()
                },
            )
            for run_dir, record in zip(run_dirs, records, strict=True)
        ]


def _write_files(run_dir: Path, files: Mapping[str, bytes]) -> None:
    for name, data in files.items():
        path = run_dir / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)


class RayBackend(Backend):
    """Runs as Ray tasks, each reserving ``num_cpus`` CPUs.

    Args:
        address: the cluster to use, as ``ray.init`` takes it: ``"auto"`` (the cluster this
            machine is a node of), ``"ray://host:10001"`` (Ray Client), ``"host:6379"``. None
            starts a local Ray instance for the duration of the runs, unless this process is
            already connected to Ray (``ray.init`` called before), which is then used.
        num_cpus: CPUs each run reserves (Ray schedules no more runs on a node than its CPUs
            allow); the run's torch gets as many threads (at least 1).
        max_retries: times Ray restarts a run whose worker process or node died before it is
            recorded as failed.

    Raises:
        DependencyNotInstalled: Ray is not installed.
    """

    def __init__(
        self, address: str | None = None, num_cpus: float = 1.0, max_retries: int = 3
    ) -> None:
        self._ray = _import_ray()
        if num_cpus <= 0 or max_retries < 0:
            raise ExperimentError(
                f"num_cpus must be positive and max_retries not negative, received {num_cpus}, "
                f"{max_retries}"
            )
        self.address, self.num_cpus, self.max_retries = address, num_cpus, max_retries

    def __str__(self) -> str:
        where = self.address or "a local instance"
        return f"Ray at {where}, {self.num_cpus:g} CPU(s) per run"

    def parallel(self, todo: Sequence[RunSpec]) -> int:
        """A batch per arm at least: the cluster's size is not known before it runs."""
        return len(todo)

    def run_batches(
        self, function: Function, batches: Sequence[Sequence[RunSpec]], root: Path, log: RunLog
    ) -> Runs:
        """Submit one task per batch of runs, then write each run's folder as its task returns."""
        ray = self._ray
        started = self._connect()
        pending: dict[Any, Sequence[RunSpec]] = {}
        try:
            self._check_capacity(log)
            task = ray.remote(_run_task).options(
                num_cpus=self.num_cpus,
                max_retries=self.max_retries,
                retry_exceptions=False,  # the run function's own errors are failed runs
                name="stlreward-run",
            )
            threads = max(1, int(self.num_cpus))
            pending = {task.remote(function, batch, threads): batch for batch in batches}
            yield from _as_they_end(
                pending,
                lambda waiting: ray.wait(waiting, num_returns=1, timeout=30.0)[0],
                lambda ref, batch: self._collect(ref, batch, root),
            )
        except BaseException:  # Ctrl-C, or the caller stopped early: stop the rest
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        finally:
            if started:
                ray.shutdown()

    def _connect(self) -> bool:
        """Connect to Ray unless connected; True if this call connected (and must disconnect)."""
        ray = self._ray
        if ray.is_initialized():
            return False
        try:
            if self.address is None and "RAY_ADDRESS" not in os.environ:
                # A private instance for these runs only: no dashboard to start or leave behind.
                ray.init(include_dashboard=False)
            else:
                ray.init(address=self.address)
        except ConnectionError as error:
            raise ExperimentError(f"cannot reach Ray at {self.address}: {error}") from error
        return True

    def _check_capacity(self, log: RunLog) -> None:
        cpus = self._ray.cluster_resources().get("CPU", 0.0)
        if cpus < self.num_cpus:
            # Not an error: an autoscaling cluster may add nodes once the tasks wait for them.
            log.line(
                f"  warning: each run asks for {self.num_cpus:g} CPU(s) and the Ray cluster "
                f"has {cpus:g} now; runs wait until a node with enough CPUs joins"
            )

    def _collect(self, ref: Any, batch: Sequence[RunSpec], root: Path) -> list[Record]:
        """Write a returned batch into its runs' folders (each record last); return the records."""
        returned: list[tuple[Record, dict[str, bytes]]]
        try:
            returned = self._ray.get(ref)
        except self._ray.exceptions.RayError as error:  # its worker or node died, retries spent
            message = f"its Ray task failed after {self.max_retries} retries: "
            message += f"{type(error).__name__}: {error}"
            returned = [(failure_record(spec, message, ""), {}) for spec in batch]
        for spec, (record, files) in zip(batch, returned, strict=True):
            _write_files(root / spec.run_id, files)
            save_record(root / spec.run_id, record)
        return [record for record, _ in returned]
