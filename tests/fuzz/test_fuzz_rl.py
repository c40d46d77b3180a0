"""Environment actions and observation streams: a correct step or reward, or a clear error."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from hypothesis import given
from hypothesis import strategies as st

import stlreward as sr
import stlreward.envs  # noqa: F401  (registers stlreward/Quadrotor-v0)
from stlreward.envs.quadrotor_v0 import QuadrotorVectorEnv
from stlreward.integrations.sb3 import STLReplayBuffer
from stlreward.shaping import PartialSignalRecorder
from tests.fuzz.utils import FUZZ, SMALL_FUZZ

actions = st.one_of(
    st.lists(
        st.one_of(st.floats(-2, 2), st.sampled_from([np.nan, np.inf, -np.inf, 1e308])),
        min_size=0,
        max_size=6,
    ).map(np.array),
    st.sampled_from(
        [
            np.zeros((1, 4)),
            np.zeros((4, 1)),
            np.float64(0.5),
            "1,2,3,4",
            None,
            ["a", 1, 2, 3],
            np.zeros(4, dtype=complex),
            np.zeros(4, dtype=bool),
        ]
    ),
)


@pytest.fixture(scope="module")
def quadrotor():
    env = gym.make("stlreward/Quadrotor-v0", disable_env_checker=True)
    env.reset(seed=0)
    return env


@SMALL_FUZZ
@given(action=actions)
def test_quadrotor_actions_step_or_are_refused(quadrotor, action):
    try:
        obs, reward, terminated, truncated, _ = quadrotor.step(action)
    except ValueError as error:  # the env's documented refusal of a bad action
        message = str(error)
    else:
        message = ""
    if message:
        assert "action" in message
        return
    assert np.isfinite(obs).all()
    assert np.isfinite(reward)
    if terminated or truncated:
        quadrotor.reset(seed=1)


@SMALL_FUZZ
@given(action=actions)
def test_quadrotor_vector_actions_step_or_are_refused(action):
    envs = QuadrotorVectorEnv(num_envs=2)
    envs.reset(seed=0)
    batch = np.stack([np.zeros(4), action]) if np.shape(action) == (4,) else action
    try:
        obs, rewards, *_ = envs.step(batch)
    except ValueError as error:
        message = str(error)
    else:
        message = ""
    if message:
        assert "actions" in message
        return
    assert np.isfinite(obs).all()
    assert np.isfinite(rewards).all()


@st.composite
def streams(draw: st.DrawFn) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Observations of n envs with NaN in the entries the spec never reads, and episode ends."""
    n_envs = draw(st.integers(1, 2))
    steps = draw(st.integers(1, 40))
    values = draw(st.lists(st.floats(-2, 2), min_size=steps + 1, max_size=steps + 1))
    obs = np.zeros((steps + 1, n_envs, 3), dtype=np.float32)
    obs[:, :, 0] = np.array(values)[:, None] + np.arange(n_envs)
    unread = draw(
        st.lists(st.sampled_from([np.nan, np.inf, 1.0]), min_size=steps + 1, max_size=steps + 1)
    )
    obs[:, :, 1:] = np.array(unread)[:, None, None]
    ends = np.array(
        draw(st.lists(st.sampled_from([0, 0, 0, 0, 1, 2]), min_size=steps, max_size=steps))
    )
    return n_envs, obs, ends == 1, ends == 2


@FUZZ
@given(streams(), st.integers(1, 6), st.booleans())
def test_nan_in_unread_entries_changes_no_reward(stream, partial_length, sliding):
    n_envs, obs, terminated, truncated = stream
    shaper = sr.BHNR("G(x < 1)", "classical", terminal_reward=None)
    space = spaces.Box(-np.inf, np.inf, (3,))
    buffer = STLReplayBuffer(
        64 * n_envs,
        space,
        spaces.Discrete(2),
        n_envs=n_envs,
        shaper=shaper,
        signal_map={"x": 0},
        partial_length=partial_length,
        sliding=sliding,
    )
    oracle = PartialSignalRecorder(
        shaper, {"x": 0}, n_envs, partial_length=partial_length, sliding=sliding
    )
    expected = np.full((len(terminated), n_envs), np.nan)
    for t in range(len(terminated)):
        done = terminated[t] | truncated[t]
        infos = [{"TimeLimit.truncated": True} if truncated[t] else {}] * n_envs
        # After an episode's end the env resets; the next step starts from the reset obs,
        # which is this step's next obs in this synthetic stream (SB3 stores the terminal one).
        buffer.add(
            obs[t],
            obs[t + 1],
            np.zeros((n_envs, 1)),
            np.zeros(n_envs),
            np.full(n_envs, done),
            infos,
        )
        for step in oracle.add(
            obs[t + 1], np.full(n_envs, terminated[t]), np.full(n_envs, truncated[t])
        ):
            expected[step.payload, step.env] = step.reward
    buffer.update_rewards()
    steps = len(terminated)
    complete = buffer.complete[:steps]
    np.testing.assert_array_equal(complete, ~np.isnan(expected))
    np.testing.assert_allclose(buffer.rewards[:steps][complete], expected[complete], rtol=1e-6)
