"""Tests of :class:`stlreward.shaping.PartialSignalRecorder` against a naive oracle."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import stlreward as sr
from stlreward.errors import (
    MissingSignalError,
    SemanticsError,
    ShapingError,
    SignalShapeError,
    SignalValueError,
)
from stlreward.shaping import (
    EnvReward,
    EpisodeRobustness,
    PartialSignalRecorder,
    PastWindowRobustness,
)
from tests.shaping.utils import AT_CUT, delivery_steps, segment_rewards

ROOT = Path(__file__).resolve().parents[2]
SPEC = "G(F[0,2](x > 0) & (y < 1))"
N_ENVS = 3


def _random_stream(seed: int, events: int = 80) -> list[tuple]:
    """Steps (samples, terminated, truncated, active) with random episode ends, skipped
    sub-envs and flushes of random sub-envs."""
    rng = np.random.default_rng(seed)
    stream: list[tuple] = []
    for _ in range(events):
        if rng.random() < 0.08:
            stream.append(("flush", np.flatnonzero(rng.random(N_ENVS) < 0.5)))
            continue
        ends = rng.random(N_ENVS)
        stream.append(
            (
                "step",
                rng.normal(0.3, 1.0, size=(N_ENVS, 2)).round(1),
                ends < 0.06,
                (ends >= 0.06) & (ends < 0.12),
                rng.random(N_ENVS) < 0.9,
            )
        )
    return stream


def _close_run(
    expected: dict,
    run: list,
    env: int,
    cut_event: int | None,
    shaper: sr.BHNR,
    length: int,
    sliding: bool,
    terminal: float | None,
) -> None:
    """Add a run's steps (event, step index, sample, terminated) to ``expected`` at the events
    they are delivered at; a run never cut (``cut_event`` None) leaves the rest pending."""
    if not run:
        return
    samples = np.array([sample for _, _, sample, _ in run])
    rewards = segment_rewards(shaper, {"x": samples[:, 0], "y": samples[:, 1]}, length, sliding)
    dues = delivery_steps(len(run), length, sliding)
    for (_, index, _, term), reward, due in zip(run, rewards, dues, strict=True):
        at = run[due][0] if due != AT_CUT else cut_event
        if at is not None:
            replaced = term and terminal is not None
            expected[at][(env, index)] = terminal if replaced else reward
    run.clear()


def _oracle(
    shaper: sr.BHNR, stream: list[tuple], length: int, sliding: bool, terminal: float | None
) -> dict[int, dict[tuple[int, int], float]]:
    """Event index -> {(env, step index): reward} delivered at that event, by plain loops."""
    expected: dict[int, dict[tuple[int, int], float]] = {i: {} for i in range(len(stream))}
    options = (shaper, length, sliding, terminal)
    for env in range(N_ENVS):
        run: list[tuple[int, int, np.ndarray, bool]] = []
        count = 0
        for event, item in enumerate(stream):
            if item[0] == "flush":
                if env in item[1]:
                    _close_run(expected, run, env, event, *options)
                continue
            _, samples, terminated, truncated, active = item
            if not active[env]:
                continue
            run.append((event, count, samples[env], bool(terminated[env])))
            count += 1
            if terminated[env] or truncated[env]:
                _close_run(expected, run, env, event, *options)
        _close_run(expected, run, env, None, *options)  # still open at the end: pending
    return expected


@pytest.mark.parametrize("sliding", [False, True])
@pytest.mark.parametrize(("semantics", "terminal"), [("classical", -2.0), ("filtering", "worst")])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recorder_delivers_what_the_naive_oracle_delivers(sliding, semantics, terminal, seed):
    length = 4
    shaper = sr.BHNR(SPEC, semantics, terminal_reward=terminal)
    recorder = PartialSignalRecorder(
        shaper, {"x": 0, "y": 1}, N_ENVS, partial_length=length, sliding=sliding
    )
    stream = _random_stream(seed)
    expected = _oracle(shaper, stream, length, sliding, 0.0 if terminal == "worst" else terminal)
    for event, item in enumerate(stream):
        if item[0] == "flush":
            delivery = recorder.flush(item[1])
        else:
            _, samples, terminated, truncated, active = item
            delivery = recorder.add(samples, terminated, truncated, active=active)
        got = {(step.env, step.payload): step.reward for step in delivery}
        assert got.keys() == expected[event].keys(), f"event {event}"
        for key, reward in got.items():
            np.testing.assert_allclose(reward, expected[event][key], rtol=1e-12, err_msg=str(key))


@pytest.mark.parametrize("sliding", [False, True])
@pytest.mark.parametrize("seed", [3, 4])
def test_batches_of_steps_deliver_what_single_steps_deliver(sliding, seed):
    length = 4
    shaper = sr.BHNR(SPEC, "classical", terminal_reward=-2.0)
    recorder = PartialSignalRecorder(
        shaper, {"x": 0, "y": 1}, N_ENVS, partial_length=length, sliding=sliding
    )
    stream = [
        item if item[0] == "flush" else (*item[:4], np.ones(N_ENVS, dtype=bool))
        for item in _random_stream(seed, events=120)
    ]
    expected = _oracle(shaper, stream, length, sliding, -2.0)
    rng = np.random.default_rng(seed)
    event = 0
    while event < len(stream):
        if stream[event][0] == "flush":
            got, want = recorder.flush(stream[event][1]), expected[event]
            event += 1
        else:
            end, size = event, rng.integers(1, 9)
            while end < len(stream) and stream[end][0] == "step" and end - event < size:
                end += 1
            steps = stream[event:end]
            got = recorder.add_steps(*(np.stack([step[i] for step in steps]) for i in (1, 2, 3)))
            want = {key: r for i in range(event, end) for key, r in expected[i].items()}
            event = end
        delivered = {(step.env, step.payload): step.reward for step in got}
        assert delivered.keys() == want.keys()
        for key, reward in delivered.items():
            np.testing.assert_allclose(reward, want[key], rtol=1e-12, err_msg=str(key))


@pytest.mark.parametrize(
    "make",
    [
        lambda: PastWindowRobustness(SPEC, 3, "classical", terminal_reward=-1.0),
        lambda: EpisodeRobustness(SPEC, "classical"),
        lambda: EnvReward(terminal_reward=5.0),
    ],
)
def test_baselines_deliver_the_same_in_batches(make):
    stream = [item for item in _random_stream(5, events=150) if item[0] == "step"]
    rewards = np.random.default_rng(5).normal(size=(len(stream), N_ENVS))
    one = PartialSignalRecorder(make(), {"x": 0, "y": 1}, N_ENVS)
    sequential = {}
    for t, (_, samples, terminated, truncated, _) in enumerate(stream):
        for step in one.add(samples, terminated, truncated, env_rewards=rewards[t]):
            sequential[(step.env, step.payload)] = (step.reward, step.terminated, step.truncated)
    batched = PartialSignalRecorder(make(), {"x": 0, "y": 1}, N_ENVS)
    got = {}
    for start in range(0, len(stream), 7):
        steps = stream[start : start + 7]
        delivery = batched.add_steps(
            *(np.stack([s[i] for s in steps]) for i in (1, 2, 3)),
            env_rewards=rewards[start : start + 7],
        )
        got.update({(s.env, s.payload): (s.reward, s.terminated, s.truncated) for s in delivery})
    assert got == sequential
    assert len(got) == len(stream) * N_ENVS


def test_flags_are_delivered_apart_and_only_termination_is_replaced():
    shaper = sr.BHNR("G(G[0,1](x < 1))", "classical", terminal_reward=-5.0)
    recorder = PartialSignalRecorder(shaper, {"x": 0}, 2, partial_length=10)
    recorder.add(np.array([[0.0], [0.0]]), [False, False], [False, False])
    delivery = recorder.add(np.array([[0.5], [0.5]]), [True, False], [False, True])
    steps = sorted(delivery)
    assert [(s.env, s.payload, s.reward, s.terminated, s.truncated) for s in steps] == [
        (0, 0, 0.5, False, False),  # G[0,1](x < 1) on [0, 0.5] at 0: min(1 - 0, 1 - 0.5)
        (0, 1, -5.0, True, False),  # terminated: the terminal reward
        (1, 0, 0.5, False, False),
        (1, 1, 0.5, False, True),  # truncated: keeps its reward, 1 - 0.5
    ]


def test_payloads_come_back_with_their_steps():
    recorder = PartialSignalRecorder(sr.BHNR("G(x < 1)"), {"x": 0}, 2, partial_length=2)
    recorder.add(np.zeros((2, 1)), [False, False], [False, False], payloads=[("a", 0), ("b", 0)])
    delivery = recorder.add(np.zeros((2, 1)), [False, False], [False, False], payloads="same")
    assert [(step.env, step.payload) for step in delivery] == [
        (0, ("a", 0)),
        (0, "same"),
        (1, ("b", 0)),
        (1, "same"),
    ]


def test_an_episode_longer_than_the_history_grows_it():
    shaper = EpisodeRobustness("G(x > 0)", "classical")
    recorder = PartialSignalRecorder(shaper, {"x": 0}, 1)
    xs = np.arange(1.0, 200.0)
    for x in xs[:-1]:
        assert recorder.add(np.array([[x]]), [False], [False]).rewards.tolist() == [0.0]
    assert recorder.add(np.array([[xs[-1]]]), [False], [True]).rewards.tolist() == [1.0]


def test_pending_counts_open_steps():
    recorder = PartialSignalRecorder(sr.BHNR("G(x < 1)"), {"x": 0}, 2, partial_length=3)
    recorder.add(np.zeros((2, 1)), [False, False], [False, False])
    recorder.add(np.zeros((2, 1)), [False, False], [False, False], active=[True, False])
    assert recorder.pending.tolist() == [2, 1]
    assert recorder.max_delay == 2
    assert len(recorder.flush()) == 3
    assert recorder.pending.tolist() == [0, 0]


def test_option_errors_name_the_problem():
    shaper = sr.BHNR("G(x < 1)")
    with pytest.raises(ShapingError, match=r"needs partial_length.*received None"):
        PartialSignalRecorder(shaper, {"x": 0})
    with pytest.raises(ShapingError, match="received 0"):
        PartialSignalRecorder(shaper, {"x": 0}, partial_length=0)
    with pytest.raises(ShapingError, match="num_envs must be a positive integer, received 0"):
        PartialSignalRecorder(shaper, {"x": 0}, 0, partial_length=3)
    with pytest.raises(ShapingError, match="sliding=True is a BHNR option"):
        PartialSignalRecorder(EnvReward(), None, sliding=True)
    with pytest.raises(TypeError, match="received str"):
        PartialSignalRecorder("G(x < 1)", {"x": 0}, partial_length=3)  # type: ignore[arg-type]
    with pytest.raises(MissingSignalError, match=r"signal 'x'.*it maps: 'y'"):
        PartialSignalRecorder(shaper, {"y": 0}, partial_length=3)
    with pytest.raises(SemanticsError, match="classical semantics has ⊥ = -inf"):
        PartialSignalRecorder(sr.BHNR("G(x < 1)", "classical"), {"x": 0}, partial_length=3)


def test_input_errors_name_the_problem():
    recorder = PartialSignalRecorder(sr.BHNR("G(x < 1)"), {"x": 0}, 2, partial_length=3)
    with pytest.raises(
        ShapingError, match=r"terminated needs one entry .*num_envs=2.*shape \(3,\)"
    ):
        recorder.add(np.zeros((2, 1)), [False] * 3, [False, False])
    with pytest.raises(SignalShapeError, match=r"signal 'x' has shape \(3,\)"):
        recorder.add(np.zeros((3, 1)), [False, False], [False, False])
    with pytest.raises(ShapingError, match="payloads needs one entry .* received 3"):
        recorder.add(np.zeros((2, 1)), [False, False], [False, False], payloads=[1, 2, 3])
    with pytest.raises(ShapingError, match="EnvReward.* needs env_rewards"):
        PartialSignalRecorder(EnvReward(), None, 2).add(np.zeros((2, 1)), [0, 0], [0, 0])


def test_custom_training_loop_example_runs():
    result = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "custom_training_loop.py"), "--steps", "150"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert "delivered" in result.stdout


def test_a_non_finite_signal_names_the_step_and_the_sub_environment():
    shaper = sr.BHNR("G(x < 1)", "classical", terminal_reward=None)
    recorder = PartialSignalRecorder(shaper, {"x": 0}, num_envs=2, partial_length=3)
    for _ in range(4):
        recorder.add(np.zeros((2, 1)), [False, False], [False, False])
    with pytest.raises(SignalValueError, match=r"'x' is inf at step 4 of sub-environment 0"):
        recorder.add(np.array([[np.inf], [0.0]]), [False, False], [False, False])
    # A skipped (inactive) sub-environment may hold anything; its steps do not count.
    recorder.add(np.array([[np.nan], [0.0]]), [False, False], [False, False], active=[False, True])
    batch = np.zeros((3, 2, 1))
    batch[2, 1, 0] = np.nan
    with pytest.raises(SignalValueError, match=r"'x' is nan at step 7 of sub-environment 1"):
        recorder.add_steps(batch, np.zeros((3, 2)), np.zeros((3, 2)))


def test_scalar_and_vector_uses_are_checked_against_the_map():
    shaper = sr.BHNR("G(x < 1 & norm(v) < 2)", "classical", terminal_reward=None)
    recorder = PartialSignalRecorder(shaper, {"x": slice(0, 2), "v": slice(0, 2)}, partial_length=3)
    with pytest.raises(SignalShapeError, match=r"'x' is used as a scalar .* 2 components .*slice"):
        recorder.add(np.zeros((1, 3)), [False], [False])
    with pytest.raises(SignalShapeError, match=r"'v' is used as a vector .*\(source 1\)"):
        PartialSignalRecorder(shaper, {"x": 0, "v": 1}, partial_length=3).check_observation_shape(
            (3,)
        )


def test_signal_functions_receive_the_info_they_are_given():
    seen = []
    recorder = PartialSignalRecorder(
        sr.BHNR("G(x < 1)", "classical", terminal_reward=None),
        {"x": lambda obs, info: seen.append(info) or obs[..., 0]},
        num_envs=2,
        partial_length=3,
    )
    gymnasium_info = {"t": np.array([1, 2]), "_t": np.array([True, True])}
    recorder.add(np.zeros((2, 1)), [False] * 2, [False] * 2, gymnasium_info)
    recorder.add_steps(np.zeros((2, 2, 1)), np.zeros((2, 2)), np.zeros((2, 2)), ["a", "b"])
    assert seen == [gymnasium_info, ["a", "b"]]
