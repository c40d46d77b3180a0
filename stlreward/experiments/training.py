"""The training loop of a batch of runs, written once for every case study: train a chunk,
evaluate on schedule, checkpoint now and then, log, report progress.

A case study supplies what each of those means for its learner as a :class:`Batch`, and
:func:`train_batch` drives it::

    checkpoint = BatchCheckpoint(contexts)
    batch = MyBatch(specs, contexts, saved=checkpoint.load())  # a stopped batch continues
    seconds = train_batch(batch, config.steps, config.evaluation.every, contexts, checkpoint)
    results = batch.results()                                  # the study's final evaluation
    checkpoint.remove()

The loop, in full (what :func:`train_batch` does)::

    while batch.steps_done < steps:
        if checkpoint is due: save batch.state()            # between chunks only
        batch.train(on_step)                                # one rollout and its update, ...
        batch.log()                                         # what the chunk adds to the logs
        report progress
    # on_step(step), after every env step of a chunk: evaluate at the first step at or past
    # each multiple of `every` (not at or past `steps`: the final evaluation is the study's)

A learner that keeps its own loop (``learn(total, on_step=...)``) trains its whole run as one
chunk, calling ``on_step`` from its callback; such a batch is never checkpointed midway.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from stlreward.experiments.checkpoint import BatchCheckpoint
from stlreward.experiments.records import RunContext

__all__ = ["Batch", "Cadence", "train_batch"]


@dataclass
class Cadence:
    """The loop's own bookkeeping of one batch: saved with the batch's state, so that a
    resumed batch evaluates on the same steps and reports its training time over every
    attempt."""

    next_evaluation: int
    """the env step at or past which the next evaluation happens (``every`` at the start)"""
    seconds: float = 0.0
    """wall time of earlier attempts, up to the checkpoint this attempt resumed from"""
    evaluation_seconds: float = 0.0
    """wall time spent in evaluations (:meth:`Batch.evaluate`), over every attempt"""


class Batch(Protocol):
    """A batch of runs as :func:`train_batch` drives it: what a case study implements."""

    @property
    def cadence(self) -> Cadence:
        """The loop's bookkeeping; part of :meth:`state`, so it is checkpointed with it."""
        ...

    @property
    def steps_done(self) -> int:
        """Env steps trained so far (per run)."""
        ...

    def train(self, on_step: Callable[[int], None]) -> None:
        """Train one chunk (a rollout and its update; or the whole run, for a learner that
        keeps its own loop), calling ``on_step(steps_done)`` after every env step."""
        ...

    def evaluate(self, step: int) -> None:
        """Evaluate every run's policy at env step ``step`` and log it (``eval.csv``)."""
        ...

    def log(self) -> None:
        """Log what the last chunk adds (episodes, rollouts, spec statistics)."""
        ...

    def state(self) -> Any:
        """The picklable state a checkpoint saves and :meth:`BatchCheckpoint.load` gives back:
        everything needed to continue, :attr:`cadence` included. Called only when
        :func:`train_batch` has a checkpoint."""
        ...


def train_batch(
    batch: Batch,
    steps: int,
    every: int,
    contexts: Sequence[RunContext],
    checkpoint: BatchCheckpoint | None = None,
) -> float:
    """Train ``batch`` up to ``steps`` env steps, evaluating every ``every`` steps (0: never
    during training) and saving ``batch.state()`` whenever ``checkpoint`` is due, between
    chunks. Returns the training's wall time without evaluations, over every attempt.

    An evaluation happens at the first env step at or past each multiple of ``every``,
    inside the chunk (on the policy of the last update), and only before ``steps``: the
    study evaluates the final policy itself, for its results.
    """
    cadence = batch.cadence
    start = time.perf_counter()

    def on_step(step: int) -> None:
        if every and step >= cadence.next_evaluation:
            cadence.next_evaluation = (step // every + 1) * every
            if step < steps:
                began = time.perf_counter()
                batch.evaluate(step)
                cadence.evaluation_seconds += time.perf_counter() - began
        for context in contexts:
            context.progress(step, steps)

    while batch.steps_done < steps:
        if checkpoint is not None and checkpoint.due():
            cadence.seconds += time.perf_counter() - start
            start = time.perf_counter()
            checkpoint.save(batch.state())
        batch.train(on_step)
        batch.log()
        for context in contexts:
            context.progress(batch.steps_done, steps)
    cadence.seconds += time.perf_counter() - start
    return cadence.seconds - cadence.evaluation_seconds
