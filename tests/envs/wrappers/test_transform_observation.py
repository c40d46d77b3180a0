"""The stateless observation wrappers: goal-relative, rotor speeds, heading velocity, near-goal."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from stlreward.envs import QuadrotorEnv, QuadrotorVectorEnv
from stlreward.envs._dynamics import quaternion_to_euler
from stlreward.envs.wrappers import (
    GoalRelativeObservation,
    HeadingVelocityObservation,
    NearGoalErrorObservation,
    RotorSpeedObservation,
)
from stlreward.envs.wrappers import vector as vw
from stlreward.envs.wrappers._append import _appended
from stlreward.envs.wrappers._features import rows
from stlreward.errors import EnvError

from .utils import HOVER, SEED, info_of, place

# Nose along +y: yaw 90 deg.
TURNED = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]


def observe(envs: vw.GoalRelativeObservation) -> np.ndarray:
    """What the wrapper stack shows for the env's present state."""
    obs = envs.unwrapped._batch.observations()
    stack, layers = envs, []
    while stack is not envs.unwrapped:
        layers.append(stack)
        stack = stack.env
    for layer in reversed(layers):
        obs = _appended(obs, layer.feature.values(rows(info_of(envs))))
    return obs


@pytest.mark.parametrize(
    "wrap",
    [
        GoalRelativeObservation,
        RotorSpeedObservation,
        HeadingVelocityObservation,
        lambda env: NearGoalErrorObservation(env, 0.1, "heading"),
    ],
)
def test_check_env_passes(wrap) -> None:  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the checker recommends the raw env; here the wrapped one is what is checked
        warnings.filterwarnings("ignore", message=".*different from the unwrapped")
        check_env(wrap(QuadrotorEnv()), skip_render_check=True)


def test_goal_relative_is_the_offset_in_the_world_or_the_heading_frame() -> None:
    envs = vw.GoalRelativeObservation(QuadrotorVectorEnv(2), frame="heading")
    envs = vw.GoalRelativeObservation(envs.env, frame="world")  # the world one, on the same env
    heading = vw.GoalRelativeObservation(QuadrotorVectorEnv(2), frame="heading")
    for stack in (envs, heading):
        stack.reset(seed=SEED)
        place(stack, [[0.0, 0.0, 1.0]] * 2, [[0.02, 0.0, 1.03]] * 2, quaternion=[TURNED] * 2)
    np.testing.assert_allclose(observe(envs)[:, 16:19], [[0.02, 0.0, 0.03]] * 2, atol=1e-6)
    np.testing.assert_allclose(observe(heading)[:, 16:19], [[0.0, -0.02, 0.03]] * 2, atol=1e-6)
    assert heading.observation_layout["goal_relative"] == slice(16, 19)


def test_rotor_speeds_are_relative_to_hover() -> None:
    env = RotorSpeedObservation(QuadrotorEnv())
    obs, _ = env.reset(seed=SEED)
    np.testing.assert_allclose(obs[16:20], 0.0, atol=1e-6)  # the rotors start at hover
    obs, *_, info = env.step(np.ones(4, dtype=np.float32))
    np.testing.assert_allclose(obs[16:20], info["rotor_speed"] / HOVER - 1, rtol=1e-6)
    assert (obs[16:20] > 0).all()
    assert env.observation_space.contains(obs)


def test_heading_velocity_is_forward_for_a_nose_along_the_motion() -> None:
    envs = vw.HeadingVelocityObservation(QuadrotorVectorEnv(1))
    envs.reset(seed=SEED)
    place(envs, [[0.0, 0.0, 1.0]], [[0.0, 0.0, 1.0]], [TURNED], velocity=[[0.0, 0.5, 0.1]])
    obs = observe(envs)[0]
    np.testing.assert_allclose(obs[6:9], [0.0, 0.5, 0.1], atol=1e-6)  # the paper's: world frame
    np.testing.assert_allclose(obs[16:19], [0.5, 0.0, 0.1], atol=1e-6)


def test_the_near_goal_error_is_the_offset_over_the_radius_clipped() -> None:
    envs = vw.NearGoalErrorObservation(QuadrotorVectorEnv(2), radius=0.1)
    envs.reset(seed=SEED)
    place(envs, [[0.0, 0.0, 1.02], [0.0, 0.0, 0.0]], [[0.03, -0.05, 1.0], [2.0, 0.0, -3.0]])
    obs = observe(envs)
    np.testing.assert_allclose(obs[:, 16:19], [[0.3, -0.5, -0.2], [1.0, 0.0, -1.0]], atol=1e-6)
    assert envs.single_observation_space.contains(obs[0])


@settings(max_examples=25, deadline=None)
@given(turn=st.floats(-np.pi, np.pi), seed=st.integers(0, 2**16))
def test_heading_frame_values_do_not_change_when_the_whole_scene_turns_about_z(
    turn: float, seed: int
) -> None:
    """The same flight seen from a room turned by ``turn`` about z: the heading-frame values are
    the same, so a policy that reads them acts the same whatever its heading."""
    envs = vw.NearGoalErrorObservation(
        vw.HeadingVelocityObservation(
            vw.GoalRelativeObservation(QuadrotorVectorEnv(2), frame="heading")
        ),
        radius=0.1,
        frame="heading",
    )
    envs.reset(seed=[seed, seed])
    batch = envs.unwrapped._batch
    rng = np.random.default_rng(seed)
    batch.goal[:, :] = batch.state[0:3, :1] + rng.uniform(-0.2, 0.2, (3, 1))
    c, s = np.cos(turn), np.sin(turn)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    for part in (slice(0, 3), slice(3, 6)):
        batch.state[part, 1] = rotation @ batch.state[part, 0]
    batch.goal[:, 1] = rotation @ batch.goal[:, 0]
    w, x, y, z = batch.state[6:10, 0]  # (cos t/2, 0, 0, sin t/2) times the attitude
    hc, hs = np.cos(turn / 2), np.sin(turn / 2)
    batch.state[6:10, 1] = [hc * w - hs * z, hc * x - hs * y, hc * y + hs * x, hc * z + hs * w]
    batch.euler = quaternion_to_euler(batch.state[6:10])
    obs = observe(envs)
    np.testing.assert_allclose(obs[1, 16:], obs[0, 16:], atol=2e-5)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: GoalRelativeObservation(QuadrotorEnv(), frame="body"), "frame must be"),
        (lambda: NearGoalErrorObservation(QuadrotorEnv(), radius=0.0), "radius must be"),
        (lambda: RotorSpeedObservation(RotorSpeedObservation(QuadrotorEnv())), "wrap with it once"),
    ],
)
def test_bad_arguments_are_errors(make, message: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(EnvError, match=message):
        make()
