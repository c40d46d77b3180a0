"""The quadrotor's batch state as checkpoints hold it: today's and the layout of checkpoints
already on disk, which keep the training loop's counters as fields of their own."""

from __future__ import annotations

import pickle

from stlreward.experiments.training import Cadence
from stlreward.studies.quadrotor.training import _Training


def fields_of_a_checkpoint_on_disk() -> dict[str, object]:
    return {
        "trainer": None,
        "eval_rows": [[{"step": 500.0}]],
        "rollout_rows": [[]],
        "spec_rows": [[]],
        "next_eval": 1000,
        "eval_seconds": 2.5,
        "seconds": 40.0,
        "validation_rows": [[]],
        "kept": [None],
    }


def test_a_checkpoint_with_the_counters_as_fields_continues_with_them() -> None:
    state = _Training.__new__(_Training)
    state.__setstate__(fields_of_a_checkpoint_on_disk())
    assert state.cadence == Cadence(next_evaluation=1000, seconds=40.0, evaluation_seconds=2.5)
    assert state.eval_rows == [[{"step": 500.0}]]
    assert not hasattr(state, "next_eval")


def test_the_state_round_trips_through_pickle() -> None:
    state = _Training(
        None,  # type: ignore[arg-type]
        eval_rows=[[]],
        rollout_rows=[[]],
        spec_rows=[[]],
        cadence=Cadence(next_evaluation=250, seconds=3.0, evaluation_seconds=1.0),
        validation_rows=[[]],
        kept=[None],
    )
    assert pickle.loads(pickle.dumps(state)) == state
