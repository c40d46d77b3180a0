"""The reference controller: it flies the env to its goals and holds them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stlreward.envs import QuadrotorVectorEnv
from stlreward.envs._dynamics import quaternion_to_euler
from stlreward.envs.controllers import GeometricController, euler_to_rotation
from stlreward.envs.quadrotor_v0 import OBSERVATION_LAYOUT
from stlreward.envs.wrappers.vector import HoverCentredAction

POSITION, GOAL = OBSERVATION_LAYOUT["position"], OBSERVATION_LAYOUT["goal"]


def test_euler_to_rotation_matches_scipy_and_the_env_quaternion() -> None:
    envs = QuadrotorVectorEnv(16)
    envs.reset(seed=3)
    quat = envs.state[:, 6:10]  # (w, x, y, z)
    euler = quaternion_to_euler(quat.T).T
    expected = Rotation.from_quat(quat[:, [1, 2, 3, 0]]).as_matrix()
    np.testing.assert_allclose(euler_to_rotation(euler), expected, atol=1e-12)
    # scipy's intrinsic "ZYX" with angles (yaw, pitch, roll) is the env's convention
    zyx = Rotation.from_euler("ZYX", euler[:, ::-1]).as_matrix()
    np.testing.assert_allclose(euler_to_rotation(euler), zyx, atol=1e-12)


def fly(action_scale: float | None, episodes: int = 12, steps: int = 1000) -> np.ndarray:
    envs = QuadrotorVectorEnv(episodes, terminate_on_collision=True)
    if action_scale is not None:
        envs = HoverCentredAction(envs, action_scale)
    controller = GeometricController(action_scale=action_scale)
    obs, _ = envs.reset(seed=1_000_000)
    distances = []
    for _ in range(steps):
        action, _ = controller.predict(obs)
        obs, _, terminated, _, _ = envs.step(action)
        assert not terminated.any()
        distances.append(np.linalg.norm(obs[:, POSITION] - obs[:, GOAL], axis=1))
    return np.array(distances)


@pytest.mark.parametrize("action_scale", [None, 0.3])
def test_controller_reaches_and_holds_every_goal(action_scale: float | None) -> None:
    distance = fly(action_scale)
    start = distance[0]
    assert (start > 0.3).any()
    assert (distance[-200:] < 0.05).all()  # within 5 cm over the whole last second
    assert (distance[-1] < 0.01).all()


def test_controller_hovers_at_a_goal_it_starts_on() -> None:
    envs = QuadrotorVectorEnv(4)
    obs, _ = envs.reset(seed=5)
    controller = GeometricController()
    obs[:, GOAL] = obs[:, POSITION]  # ask for the current position: hover there
    action, _ = controller.predict(obs)
    speeds = controller.rotor_speeds(obs)
    # the start is nearly level and nearly still: all four rotors near hover speed
    np.testing.assert_allclose(speeds, envs.params.hover_rotor_speed, rtol=0.2)
    assert action.shape == (4, 4) and action.dtype == np.float32  # noqa: PT018
