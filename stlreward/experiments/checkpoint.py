"""A batch's training state saved now and then (:class:`BatchCheckpoint`), so that a batch of
runs killed midway continues where it was instead of starting over."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from stlreward.errors import STLError
from stlreward.experiments.records import ExperimentError, RunContext, RunSpec, write_json_atomic

__all__ = [
    "BatchCheckpoint",
    "Canonical",
    "CHECKPOINT_FILE",
    "CHECKPOINT_MARK",
    "holds_checkpoint",
    "resolved_params",
]

CHECKPOINT_FILE = "checkpoint.pkl"
CHECKPOINT_MARK = "checkpoint.json"

Canonical = Callable[[Mapping[str, Any]], Mapping[str, Any]]
"""A run's params to their resolved form (a case study's
:meth:`~stlreward.experiments.registry.CaseStudy.canonical_params`)."""


def resolved_params(canonical: Canonical, params: Mapping[str, Any]) -> Any:
    """``canonical(params)`` as JSON values (tuples as lists), as a spec reads back from disk,
    so that it compares equal to a saved one."""
    return json.loads(json.dumps(canonical(params)))


def _same_run(saved: Any, spec: Mapping[str, Any], canonical: Canonical | None) -> bool:
    """Whether a spec saved with a checkpoint (JSON values) is the run ``spec`` (JSON values).

    With ``canonical``, both params are resolved first, as the runner resolves a finished
    run's: a setting retired since at its inert value, or added since at its default, is no
    change; any other difference is, and so are params this version cannot read.
    """
    if saved == spec:
        return True
    if canonical is None or not isinstance(saved, Mapping) or "params" not in saved:
        return False
    try:
        there = resolved_params(canonical, saved["params"])
    except STLError:  # a setting removed at a value that did something, or a bad value
        return False
    now = resolved_params(canonical, spec["params"])
    return {**saved, "params": there} == {**spec, "params": now}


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
        canonical: resolves a run's params before the saved runs' are compared with the
            batch's, as :func:`~stlreward.experiments.runner.run_all` resolves a finished
            run's (its ``canonical``): a checkpoint saved before a setting was retired (at
            the value that did nothing) or added (at its default) still continues.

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

    def __init__(
        self,
        contexts: Sequence[RunContext],
        every_s: float = 300.0,
        *,
        canonical: Canonical | None = None,
    ) -> None:
        if not contexts:
            raise ExperimentError("a BatchCheckpoint needs the batch's runs")
        self.contexts, self.every_s = list(contexts), float(every_s)
        self.canonical = canonical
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
        if saved is not None and self._saved_by_this_batch(saved["members"]):
            return saved["state"]
        for context in self.contexts:
            if context.dir.exists():
                shutil.rmtree(context.dir)
            context.dir.mkdir(parents=True)
        return None

    def _saved_by_this_batch(self, members: Any) -> bool:
        return (
            isinstance(members, list)
            and len(members) == len(self._members)
            and all(
                _same_run(there, now, self.canonical)
                for there, now in zip(members, self._members, strict=True)
            )
        )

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


def holds_checkpoint(run_dir: Path, spec: RunSpec, canonical: Canonical | None = None) -> bool:
    """Whether an unfinished run's folder belongs to a checkpoint of this very run (its params
    resolved by ``canonical`` first, as :class:`BatchCheckpoint` resolves them)."""
    try:
        with open(run_dir / CHECKPOINT_MARK) as handle:
            mark = json.load(handle)
    except (FileNotFoundError, json.JSONDecodeError):
        return False
    return _same_run(mark, spec.to_json(), canonical)
