"""The training loop every case study's batch runs (stlreward.experiments.training)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from stlreward.experiments.checkpoint import BatchCheckpoint
from stlreward.experiments.records import RunContext, RunSpec
from stlreward.experiments.training import Batch, Cadence, train_batch


@dataclass
class Counter:
    """A batch whose env steps are ``step_size`` at a time, ``chunk`` steps per chunk; what
    the loop did to it is in ``events``. Picklable, and its own state."""

    every: int
    chunk: int = 3
    step_size: int = 4
    done: int = 0
    events: list[tuple[str, int]] = field(default_factory=list)
    cadence: Cadence = field(init=False)
    stop_after_chunks: int | None = None

    def __post_init__(self) -> None:
        self.cadence = Cadence(next_evaluation=self.every)

    @property
    def steps_done(self) -> int:
        return self.done

    def train(self, on_step: Callable[[int], None]) -> None:
        if self.stop_after_chunks is not None:
            if self.stop_after_chunks == 0:
                raise KeyboardInterrupt
            self.stop_after_chunks -= 1
        for _ in range(self.chunk):
            self.done += self.step_size
            on_step(self.done)

    def evaluate(self, step: int) -> None:
        self.events.append(("evaluate", step))

    def log(self) -> None:
        self.events.append(("log", self.done))

    def state(self) -> Any:
        return self


def contexts(folder: Path) -> list[RunContext]:
    runs = [RunContext(RunSpec("demo", "arm", seed), folder / f"seed{seed}") for seed in (0, 1)]
    for context in runs:
        context.dir.mkdir(parents=True, exist_ok=True)
    return runs


def test_a_counter_is_a_batch() -> None:
    batch: Batch = Counter(every=10)
    assert batch.steps_done == 0


def test_evaluates_at_the_first_step_past_each_multiple_before_the_end(tmp_path: Path) -> None:
    batch = Counter(every=10)
    train_batch(batch, 40, 10, contexts(tmp_path))
    assert [step for kind, step in batch.events if kind == "evaluate"] == [12, 20, 32]
    assert [step for kind, step in batch.events if kind == "log"] == [12, 24, 36, 48]
    assert batch.cadence.next_evaluation == 50


def test_every_zero_never_evaluates_during_training(tmp_path: Path) -> None:
    batch = Counter(every=0)
    train_batch(batch, 40, 0, contexts(tmp_path))
    assert all(kind == "log" for kind, _ in batch.events)


def test_reports_progress_to_every_run(tmp_path: Path) -> None:
    runs = contexts(tmp_path)
    train_batch(Counter(every=10), 40, 10, runs)
    for context in runs:
        assert '"done": 48' in (context.dir / "status.json").read_text()


def test_a_stopped_batch_continues_from_its_checkpoint_as_if_it_had_not_stopped(
    tmp_path: Path,
) -> None:
    whole = Counter(every=10)
    train_batch(whole, 60, 10, contexts(tmp_path / "whole"))

    runs = contexts(tmp_path / "stopped")
    checkpoint = BatchCheckpoint(runs, every_s=0.0)
    assert checkpoint.load() is None
    stopped = Counter(every=10, stop_after_chunks=3)
    with pytest.raises(KeyboardInterrupt):
        train_batch(stopped, 60, 10, runs, checkpoint)
    resumed = BatchCheckpoint(runs, every_s=0.0).load()
    assert resumed is not None
    assert resumed.steps_done == 36  # saved before the fourth chunk
    resumed.stop_after_chunks = None
    seconds = train_batch(resumed, 60, 10, runs, BatchCheckpoint(runs, every_s=0.0))
    assert resumed.events == whole.events
    assert resumed.cadence.next_evaluation == whole.cadence.next_evaluation
    assert seconds >= 0.0


def test_training_time_leaves_out_the_evaluations(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    now = [0.0]
    monkeypatch.setattr("stlreward.experiments.training.time.perf_counter", lambda: now[0])

    class Timed(Counter):
        def train(self, on_step: Callable[[int], None]) -> None:
            now[0] += 10.0
            super().train(on_step)

        def evaluate(self, step: int) -> None:
            now[0] += 3.0
            super().evaluate(step)

    batch = Timed(every=10)
    seconds = train_batch(batch, 40, 10, contexts(tmp_path))
    assert (batch.cadence.seconds, batch.cadence.evaluation_seconds) == (49.0, 9.0)
    assert seconds == 40.0
