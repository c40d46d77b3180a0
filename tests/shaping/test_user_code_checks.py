"""What a user wrote, checked where the recorder calls it: a shaper's rewards, a labeller's
labels, a normaliser's output, the recorder's options; and memory sized by what is written."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.errors import ShapingError, SignalShapeError, STLError, UsageError
from stlreward.shaping import PartialSignalRecorder, slice_labeller
from stlreward.shaping.normalize import AffineRewards, ReturnStdRewards


class SliceShaper:
    """Every step of a slice earns ``value(x)``: the documented slice shaper, with the
    rewards function under test."""

    signals, vector_signals, needs_env_rewards = ("x",), frozenset(), False

    def __init__(self, value):
        self.value = value

    def rewards(self, partial):
        return self.value(partial["x"])

    def labeller(self, partial_length, sliding):
        return slice_labeller(self.rewards, partial_length, sliding)

    def resolve_terminal_reward(self):
        return None

    def __repr__(self) -> str:
        return "SliceShaper()"


def _run(shaper, steps=6, num_envs=2, partial_length=3, **options):
    recorder = PartialSignalRecorder(
        shaper, {"x": 0}, num_envs, partial_length=partial_length, **options
    )
    delivered = []
    for step in range(steps):
        obs = np.full((num_envs, 1), float(step))
        delivered.extend(recorder.add(obs, [False] * num_envs, [False] * num_envs))
    return delivered


def test_a_nan_reward_is_refused_naming_the_shaper_the_call_the_step_and_the_env():
    def nan_at_four(x):
        return np.where(x == 4.0, np.nan, x)

    with pytest.raises(ShapingError) as caught:
        _run(SliceShaper(nan_at_four))
    message = str(caught.value)
    assert "SliceShaper()" in message
    assert "label()" in message
    assert "step 4 of sub-environment 0" in message
    assert "must be finite" in message


def test_an_infinite_reward_is_refused_too():
    with pytest.raises(ShapingError, match="reward inf"):
        _run(SliceShaper(lambda x: np.full(x.shape, np.inf)))


def test_rewards_of_one_column_where_a_slice_is_due_are_refused_not_misdelivered():
    with pytest.raises(ShapingError, match=r"returned shape \(2, 1\).*expected a float array of "):
        _run(SliceShaper(lambda x: x[:, :1]))


def test_a_scalar_reward_is_refused_with_the_package_error():
    with pytest.raises(ShapingError, match="returned a float"):
        _run(SliceShaper(lambda x: 1.0))


def test_a_rewards_function_that_raises_is_named():
    def broken(x):
        raise KeyError("oops")

    with pytest.raises(ShapingError, match="SliceShaper.rewards .* raised KeyError") as caught:
        _run(SliceShaper(broken))
    assert isinstance(caught.value.__cause__, KeyError)


def test_integer_rewards_are_rewards():
    delivered = _run(SliceShaper(lambda x: x.astype(np.int64)), steps=3, num_envs=1)
    assert [step.reward for step in delivered] == [0.0, 1.0, 2.0]


class Labelled:
    """A shaper that is its own labeller, yielding what ``make(batch)`` builds."""

    signals, vector_signals, needs_env_rewards = ("x",), frozenset(), False
    memory, max_delay = 1, 0

    def __init__(self, make):
        self.make = make

    def labeller(self, partial_length, sliding):
        return self

    def label(self, batch):
        yield self.make(batch)

    def resolve_terminal_reward(self):
        return None

    def __repr__(self) -> str:
        return "Labelled()"


def _own(batch):
    return np.arange(batch.env.size)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda b: (_own(b), np.full((b.env.size, 2), 1.0), 0), r"shape \(2, 2\).*back=0"),
        (lambda b: (_own(b), np.ones(b.env.size), 0), r"shape \(2,\)"),
        (lambda b: (_own(b), [[1.0]] * b.env.size, 0), "of type list"),
        (lambda b: (_own(b), np.ones((b.env.size, 1), bool), 0), "of type an array of bool"),
        (lambda b: (_own(b), np.ones((b.env.size, 1)), -1), "back=-1"),
        (lambda b: (list(_own(b)), np.ones((b.env.size, 1)), 0), "1-d integer array of cells"),
        (
            lambda b: (_own(b), np.ones((b.env.size, 1)), 3),
            "back=3 before a cell .first cell: step 0 of",
        ),
    ],
)
def test_a_labellers_wrong_labels_are_refused(make, match):
    with pytest.raises(ShapingError, match=match):
        _run(Labelled(make), steps=1)


def test_a_shaper_missing_a_member_is_told_which():
    class NoLabeller:
        signals, vector_signals, needs_env_rewards = ("x",), frozenset(), False

        def resolve_terminal_reward(self):
            return None

    with pytest.raises(UsageError, match="which lacks labeller$"):
        PartialSignalRecorder(NoLabeller(), {"x": 0})


def test_a_terminal_reward_that_is_not_a_finite_number_is_refused():
    shaper = SliceShaper(lambda x: x)
    shaper.resolve_terminal_reward = lambda: float("nan")  # type: ignore[method-assign]
    with pytest.raises(ShapingError, match="resolve_terminal_reward.. returned nan"):
        PartialSignalRecorder(shaper, {"x": 0}, partial_length=2)


@pytest.mark.parametrize(
    ("normalize", "match"),
    [
        (lambda envs, rewards, ends: rewards * np.nan, "returned nan .* must be finite"),
        (lambda envs, rewards, ends: rewards[:1], r"returned shape \(1,\); expected \(3,\)"),
        (lambda envs, rewards, ends: 1.0, "returned float"),
    ],
)
def test_a_normalisers_output_is_checked(normalize, match):
    with pytest.raises(ShapingError, match=match):
        _run(SliceShaper(lambda x: x), steps=3, num_envs=1, normalize=normalize)


def test_options_of_the_wrong_kind_are_refused_at_construction():
    shaper = SliceShaper(lambda x: x)
    with pytest.raises(ShapingError, match="sliding must be True or False, received 'yes'"):
        PartialSignalRecorder(shaper, {"x": 0}, partial_length=2, sliding="yes")  # type: ignore[arg-type]
    with pytest.raises(ShapingError, match="normalize must be a reward normaliser.*'std'"):
        PartialSignalRecorder(shaper, {"x": 0}, partial_length=2, normalize="std")  # type: ignore[arg-type]
    for size in (2, 3):  # fewer (IndexError before) or more (silently accepted before)
        with pytest.raises(ShapingError, match=f"statistics of {size} sub-environments"):
            PartialSignalRecorder(
                shaper, {"x": 0}, 4 if size == 2 else 2, partial_length=2,
                normalize=ReturnStdRewards(num_envs=size, gamma=0.9),
            )  # fmt: skip


def test_a_normaliser_called_with_an_unknown_env_is_refused():
    rule = ReturnStdRewards(num_envs=2, gamma=0.9)
    with pytest.raises(ShapingError, match="received rewards of sub-environment 3"):
        rule(np.array([3]), np.array([1.0]), np.array([False]))


@pytest.mark.parametrize("envs", [[5], [-1], 5, ["a"], [[0, 1]]])
def test_flush_of_envs_that_do_not_exist_is_refused(envs):
    recorder = PartialSignalRecorder(SliceShaper(lambda x: x), {"x": 0}, 2, partial_length=3)
    recorder.add(np.zeros((2, 1)), [False, False], [False, False])
    with pytest.raises(ShapingError, match="envs must be"):
        recorder.flush(envs)


def test_a_huge_partial_length_allocates_only_what_is_written():
    # 10**9 steps of float64 per env would be 16 GB; the rings hold what the steps wrote.
    shaper = sr.BHNR("G(x < 1)", "classical", terminal_reward=None)
    recorder = PartialSignalRecorder(shaper, {"x": 0}, 2, partial_length=10**9)
    for _ in range(100):
        recorder.add(np.zeros((2, 1)), [False, False], [False, False])
    history = recorder._history
    assert history.capacity < 1000
    assert recorder.pending.tolist() == [100, 100]
    delivered = recorder.flush()
    assert len(delivered) == 200
    assert {step.reward for step in delivered} == {1.0}


@settings(max_examples=40, deadline=None)
@given(
    memory=st.integers(1, 300),
    batches=st.lists(st.integers(1, 40), min_size=1, max_size=8),
)
def test_rings_that_grow_reward_as_rings_of_full_size(memory, batches):
    # The same stream in a recorder whose rings start small and grow, and in windows read
    # straight from the stream: every delivered reward agrees.
    shaper = sr.BHNR("G(x < 50)", "classical", terminal_reward=None)
    recorder = PartialSignalRecorder(shaper, {"x": 0}, 1, partial_length=memory)
    stream = np.arange(sum(batches), dtype=float) % 97
    got, start = [], 0
    for size in batches:
        obs = stream[start : start + size].reshape(size, 1, 1)
        got.extend(recorder.add_steps(obs, np.zeros((size, 1), bool), np.zeros((size, 1), bool)))
        start += size
    got.extend(recorder.flush())
    expected = []
    for first in range(0, stream.size, memory):
        expected.extend(shaper.rewards({"x": stream[first : first + memory]}).tolist())
    assert [step.reward for step in got] == expected


@settings(max_examples=60, deadline=None)
@given(
    returned=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.lists(st.floats(allow_nan=True), max_size=4),
        st.text(max_size=3),
        st.none(),
        st.tuples(st.integers(0, 3), st.integers(0, 3)).map(lambda s: np.full(s, np.nan)),
    )
)
def test_whatever_a_rewards_function_returns_gives_rewards_or_the_package_error(returned):
    try:
        delivered = _run(SliceShaper(lambda x: returned), steps=3, num_envs=1)
    except STLError:
        return
    assert all(np.isfinite(step.reward) for step in delivered)


def test_affine_rewards_pass_the_check():
    delivered = _run(SliceShaper(lambda x: x), steps=3, num_envs=1, normalize=AffineRewards(2.0))
    assert [step.reward for step in delivered] == [0.0, 2.0, 4.0]


def test_every_index_of_a_signal_map_is_checked_against_the_observation():
    shaper = sr.BHNR("G(norm(pos) < 1)", "classical", terminal_reward=None)
    for signal_map in (
        {"pos": slice(5, 9)},  # past the observation (NumPy: empty)
        {"pos": slice(2, 6)},  # clipped by NumPy to two components
        {"pos": slice(0, 2), "zzz": 99},  # not read by the spec
    ):
        recorder = PartialSignalRecorder(shaper, signal_map, partial_length=2)
        with pytest.raises(SignalShapeError, match="outside an observation of shape"):
            recorder.check_observation_shape((4,))
    mismatched = sr.BHNR("G(norm(pos - goal) < 1)", "classical", terminal_reward=None)
    recorder = PartialSignalRecorder(
        mismatched, {"pos": slice(0, 3), "goal": slice(2, 4)}, partial_length=2
    )
    with pytest.raises(SignalShapeError, match="do not fit the spec.*'pos - goal'"):
        recorder.check_observation_shape((4,))
