"""The recorder and the SB3 buffers' constructors on hostile input: options of any kind, steps
of any shape, user shapers and normalisers returning anything. Each call gives a correct result
(finite rewards, each step once) or one of the package's errors; any other exception fails."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st

import stlreward as sr
from stlreward.integrations.sb3 import STLReplayBuffer, STLRolloutBuffer
from stlreward.shaping import EnvReward, PartialSignalRecorder, slice_labeller
from stlreward.shaping.normalize import AffineRewards, ReturnStdRewards
from tests.fuzz.utils import FUZZ, SMALL_FUZZ, outcome, refused

# Cheap cases (a millisecond each): a larger budget, still seconds in all.
WIDE_FUZZ = settings(FUZZ, max_examples=200)

anything = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 10**10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=3),
    st.lists(st.integers(-2, 5), max_size=3),
    st.sampled_from([np.int64(3), np.float32(2.0), np.bool_(True), np.array([1, 2]), object()]),
)
counts = st.one_of(st.integers(1, 4), anything)
normalisers = st.one_of(
    st.none(),
    st.builds(ReturnStdRewards, num_envs=st.integers(1, 4), gamma=st.floats(0, 1)),
    st.builds(AffineRewards, scale=st.floats(0.1, 10)),
    anything,
)


def _shaper(name: str):
    if name == "env":
        return EnvReward()
    if name == "bhnr":
        return sr.BHNR("G(x < 1)", "classical", terminal_reward=None)
    return sr.BHNR("G(norm(v) < 2 & F[0:2](x > 0))", dt=1.0)


signal_maps = st.one_of(
    st.just({"x": 0, "v": slice(0, 2)}),
    st.dictionaries(
        st.sampled_from(["x", "v", "zzz", "1bad"]),
        st.one_of(
            st.integers(-6, 6),
            st.builds(slice, st.integers(-6, 6), st.integers(-6, 8)),
            st.lists(st.integers(-5, 5), max_size=3),
            st.sampled_from([("a", 0), "x", None, 1.5, lambda obs, info: obs[..., 0]]),
        ),
        max_size=3,
    ),
    anything,
)


@WIDE_FUZZ
@given(
    shaper=st.sampled_from(["env", "bhnr", "vector"]),
    signal_map=signal_maps,
    num_envs=counts,
    partial_length=counts,
    sliding=st.one_of(st.booleans(), anything),
    normalize=normalisers,
)
def test_recorder_options_build_or_are_refused(
    shaper, signal_map, num_envs, partial_length, sliding, normalize
):
    outcome(
        lambda: PartialSignalRecorder(
            _shaper(shaper),
            signal_map,
            num_envs,
            partial_length=partial_length,
            sliding=sliding,
            normalize=normalize,
        )
    )


observations = st.one_of(
    st.tuples(st.integers(0, 3), st.integers(0, 4)).map(lambda shape: np.ones(shape)),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6).map(
        lambda values: np.array(values).reshape(2, -1) if len(values) % 2 == 0 else values
    ),
    st.sampled_from([np.zeros((2, 3), dtype=complex), np.full((2, 3), "a"), {"obs": 1}]),
    anything,
)
flags = st.one_of(st.lists(st.booleans(), min_size=2, max_size=2), anything)


@WIDE_FUZZ
@given(
    steps=st.lists(
        st.tuples(observations, flags, flags, st.one_of(st.none(), flags)), min_size=1, max_size=6
    ),
    flush=st.one_of(st.none(), st.lists(st.integers(-3, 4), max_size=3), anything),
    sliding=st.booleans(),
)
def test_recorder_steps_deliver_each_once_or_are_refused(steps, flush, sliding):
    shaper = sr.BHNR("G(x < 1 & F[0:1](x > -1))", dt=1.0)
    recorder = PartialSignalRecorder(
        shaper, {"x": 0}, num_envs=2, partial_length=3, sliding=sliding
    )
    delivered, recorded = [], np.zeros(2, dtype=int)
    for step in steps:
        obs, terminated, truncated, active = step
        result = outcome(lambda step=step: recorder.add(*step[:3], active=step[3]))
        if refused(result):
            continue
        delivered.extend(result)
        recorded += 1 if active is None else np.asarray(active, dtype=bool)
    result = outcome(lambda: recorder.flush(flush))
    if not refused(result):
        delivered.extend(result)
    assert all(np.isfinite(step.reward) for step in delivered)
    per_env = np.bincount([step.env for step in delivered], minlength=2)
    assert (per_env + recorder.pending == recorded).all()  # every step once, none invented


returns = st.one_of(
    anything,
    st.tuples(st.integers(0, 3), st.integers(0, 4)).map(lambda shape: np.zeros(shape)),
    st.sampled_from([np.full((1, 3), np.nan), np.full((1, 3), -np.inf), np.zeros((1, 3), bool)]),
)


class Returning:
    """A user's slice shaper that returns what the test drew, whatever it is."""

    signals, vector_signals, needs_env_rewards = ("x",), frozenset(), False

    def __init__(self, returned):
        self.returned = returned

    def labeller(self, partial_length, sliding):
        return slice_labeller(lambda partial: self.returned, partial_length, sliding)

    def resolve_terminal_reward(self):
        return None


@WIDE_FUZZ
@given(returned=returns, normalize=st.sampled_from([None, lambda e, r, d: r, lambda e, r, d: 0]))
def test_a_user_shapers_returns_give_finite_rewards_or_are_refused(returned, normalize):
    recorder = outcome(
        lambda: PartialSignalRecorder(
            Returning(returned), {"x": 0}, partial_length=3, normalize=normalize
        )
    )
    if refused(recorder):
        return
    for step in range(4):
        obs = np.array([[float(step)]])
        result = outcome(lambda obs=obs: recorder.add(obs, [False], [False]))
        if refused(result):
            return
        assert all(np.isfinite(item.reward) for item in result)


BOX = spaces.Box(-1.0, 1.0, (4,))


@SMALL_FUZZ
@given(
    kind=st.sampled_from([STLReplayBuffer, STLRolloutBuffer]),
    buffer_size=st.one_of(st.integers(1, 64), st.just(10**9)),
    n_envs=st.integers(1, 3),
    signal_map=signal_maps,
    partial_length=counts,
    normalize=normalisers,
    space=st.sampled_from(
        [BOX, spaces.Discrete(5), spaces.Dict({"a": BOX}), spaces.Box(-1, 1, (2, 2))]
    ),
)
def test_buffer_constructors_build_or_are_refused(
    kind, buffer_size, n_envs, signal_map, partial_length, normalize, space
):
    if kind is STLRolloutBuffer and buffer_size > 64:
        buffer_size = 64  # SB3's own arrays are sized by it (not the package's to refuse)
    if kind is STLReplayBuffer and buffer_size > 64:
        buffer_size = 64
    outcome(
        lambda: kind(
            buffer_size,
            space,
            spaces.Discrete(2),
            device="cpu",
            n_envs=n_envs,
            shaper=_shaper("vector"),
            signal_map=signal_map,
            partial_length=partial_length,
            normalize=normalize,
        )
    )
