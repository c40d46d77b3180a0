"""Which batch a checkpoint belongs to: the same runs with the same settings, the settings
resolved as the runner resolves a finished run's (a setting retired at its inert value, or
added at its default, is no change), and no other."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import pytest

from stlreward.experiments.batches import in_batches
from stlreward.experiments.checkpoint import BatchCheckpoint, holds_checkpoint
from stlreward.experiments.config import Retired, from_mapping, to_mapping
from stlreward.experiments.records import FAILED_FILE, RunContext, RunSpec
from stlreward.experiments.runner import run_all


@dataclass(frozen=True)
class Learner:
    RETIRED: ClassVar[dict[str, Retired]] = {"use_sde": Retired(False, "explored by gSDE")}
    gamma: float = 0.99
    epochs: int = 10


@dataclass(frozen=True)
class Settings:
    learner: Learner = field(default_factory=Learner)
    kill: bool = False
    """the batch's first attempt dies midway"""


def canonical(params: Mapping[str, Any]) -> dict[str, Any]:
    return to_mapping(from_mapping(Settings, params))


NOW = canonical({})
BEFORE_RETIREMENT = {"learner": {"gamma": 0.99, "epochs": 10, "use_sde": False}, "kill": False}
"""The same settings as a run saved them while ``use_sde`` was a setting."""


def batch(params: Mapping[str, Any], root: Path) -> list[RunContext]:
    """Two runs of ``params`` with their folders, as the runner hands them to a batch."""
    runs = [RunSpec("demo", "arm", seed, params) for seed in range(2)]
    for spec in runs:
        (root / spec.run_id).mkdir(exist_ok=True)
    return [RunContext(spec, root / spec.run_id) for spec in runs]


def test_a_checkpoint_saved_before_a_setting_was_retired_continues(tmp_path: Path) -> None:
    BatchCheckpoint(batch(BEFORE_RETIREMENT, tmp_path)).save({"step": 7})
    contexts = batch(NOW, tmp_path)
    assert all(holds_checkpoint(c.dir, c.spec, canonical) for c in contexts)
    assert BatchCheckpoint(contexts, canonical=canonical).load() == {"step": 7}


def test_a_setting_added_since_at_its_default_is_no_change(tmp_path: Path) -> None:
    saved = {"learner": {"gamma": 0.99}, "kill": False}  # before ``epochs`` existed
    BatchCheckpoint(batch(saved, tmp_path)).save({"step": 7})
    assert BatchCheckpoint(batch(NOW, tmp_path), canonical=canonical).load() == {"step": 7}


@pytest.mark.parametrize(
    "learner",
    [
        {"gamma": 0.9, "epochs": 10, "use_sde": False},  # another value of a setting
        {"gamma": 0.99, "epochs": 10, "use_sde": True},  # a retired setting that did something
        {"gamma": 0.99, "epochs": 10, "clip": 0.2},  # a setting this version does not have
    ],
    ids=["other-value", "retired-but-used", "unknown-setting"],
)
def test_a_checkpoint_of_other_settings_is_refused(tmp_path: Path, learner: dict[str, Any]) -> None:
    BatchCheckpoint(batch({"learner": learner, "kill": False}, tmp_path)).save({"step": 7})
    (tmp_path / "arm__seed1" / "log.csv").write_text("left over")
    contexts = batch(NOW, tmp_path)
    assert not any(holds_checkpoint(c.dir, c.spec, canonical) for c in contexts)
    assert BatchCheckpoint(contexts, canonical=canonical).load() is None
    assert not list(tmp_path.glob("*/*"))  # the batch starts afresh in empty folders


def test_without_canonical_settings_are_compared_as_saved(tmp_path: Path) -> None:
    BatchCheckpoint(batch(BEFORE_RETIREMENT, tmp_path)).save({"step": 7})
    contexts = batch(NOW, tmp_path)
    assert not holds_checkpoint(contexts[0].dir, contexts[0].spec)
    assert BatchCheckpoint(contexts).load() is None


def test_a_batch_with_other_runs_is_refused_however_resolved(tmp_path: Path) -> None:
    BatchCheckpoint(batch(BEFORE_RETIREMENT, tmp_path)).save({"step": 7})
    first = batch(NOW, tmp_path)[:1]  # one of the two runs alone
    assert BatchCheckpoint(first, canonical=canonical).load() is None


@in_batches(lambda spec: True)
def count_to_three(specs: list[RunSpec], contexts: list[RunContext]) -> list[dict[str, int]]:
    """Counts to 3, saving each count; the first attempt of a ``kill`` batch dies at 2."""
    checkpoint = BatchCheckpoint(contexts, every_s=0.0, canonical=canonical)
    state = checkpoint.load() or {"count": 0, "starts": 0}
    state["starts"] += 1
    while state["count"] < 3:
        checkpoint.save(state)
        if state["count"] == 2 and specs[0].params["kill"] and state["starts"] == 1:
            raise RuntimeError("killed")
        state["count"] += 1
    checkpoint.remove()
    return [dict(state) for _ in specs]


def test_the_runner_resumes_a_batch_checkpointed_before_a_setting_was_retired(
    tmp_path: Path,
) -> None:
    before = [RunSpec("demo", "arm", seed, {**BEFORE_RETIREMENT, "kill": True}) for seed in (0, 1)]
    assert run_all(before, count_to_three, tmp_path, quiet=True) == []
    assert (tmp_path / before[0].run_id / FAILED_FILE).exists()
    now = [RunSpec("demo", "arm", seed, canonical({"kill": True})) for seed in (0, 1)]
    records = run_all(now, count_to_three, tmp_path, quiet=True, canonical=canonical)
    assert [r["result"] for r in records] == [{"count": 3, "starts": 2}] * 2  # it continued
