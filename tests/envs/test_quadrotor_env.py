"""The single Gymnasium env stlreward/Quadrotor-v0 (QuadrotorEnv)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env

import stlreward.envs
from stlreward.envs import CRAZYFLIE_2, QuadrotorEnv
from stlreward.envs._dynamics import quaternion_to_euler

from .utils import ENV_ID, SEED

HOVER_ACTION = 2 * CRAZYFLIE_2.hover_rotor_speed / CRAZYFLIE_2.max_rotor_speed - 1


def test_check_env_passes() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(QuadrotorEnv(), skip_render_check=True)


def test_registered_with_a_five_second_time_limit() -> None:
    env = gym.make(ENV_ID)
    assert env.spec is not None
    assert env.spec.max_episode_steps == 1000
    assert isinstance(env.unwrapped, QuadrotorEnv)


def test_truncates_at_the_time_limit() -> None:
    env = gym.make(ENV_ID, max_episode_steps=5)
    env.reset(seed=SEED)
    action = np.full(4, HOVER_ACTION, dtype=np.float32)
    flags = [env.step(action)[3] for _ in range(5)]
    assert flags == [False, False, False, False, True]


def test_same_seed_gives_identical_rollouts() -> None:
    first, second = gym.make(ENV_ID), gym.make(ENV_ID)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(300, 4)).astype(np.float32)
    obs_a, info_a = first.reset(seed=SEED)
    obs_b, info_b = second.reset(seed=SEED)
    np.testing.assert_array_equal(obs_a, obs_b)
    for action in actions:
        step_a, step_b = first.step(action), second.step(action)
        np.testing.assert_array_equal(step_a[0], step_b[0])
        assert step_a[1:4] == step_b[1:4]
        assert step_a[4]["distance_to_goal"] == step_b[4]["distance_to_goal"]
        np.testing.assert_array_equal(step_a[4]["rotor_speed"], step_b[4]["rotor_speed"])


def test_different_seeds_give_different_goals() -> None:
    env = gym.make(ENV_ID)
    goals = {tuple(env.reset(seed=seed)[0][12:15]) for seed in range(5)}
    assert len(goals) == 5


def test_observation_layout() -> None:
    env = QuadrotorEnv()
    obs, info = env.reset(seed=SEED)
    state = env.state
    np.testing.assert_allclose(obs[0:3], state[0:3], rtol=1e-7)
    np.testing.assert_allclose(obs[3:6], quaternion_to_euler(state[6:10, None])[:, 0], rtol=1e-6)
    np.testing.assert_allclose(obs[6:9], state[3:6], rtol=1e-6)
    np.testing.assert_allclose(obs[9:12], state[10:13], rtol=1e-6)
    assert np.all(obs[12:15] >= [-1, -1, 0.5])
    assert np.all(obs[12:15] <= [1, 1, 1.5])
    assert obs[15] == 0.0
    assert info["distance_to_goal"] == pytest.approx(
        np.linalg.norm(obs[0:3] - obs[12:15]), rel=1e-6
    )
    np.testing.assert_array_equal(info["rotor_speed"], CRAZYFLIE_2.hover_rotor_speed)
    # The start box of the docs.
    assert np.all(np.abs(obs[0:2]) <= 0.1)
    assert 0.9 <= obs[2] <= 1.1
    assert np.all(np.abs(obs[3:12]) <= 0.1)


def test_reward_is_the_vanilla_reward_of_the_paper() -> None:
    env = QuadrotorEnv()
    env.reset(seed=SEED)
    rng = np.random.default_rng(1)
    for _ in range(50):
        obs, reward, *_ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        state = env.state
        expected = -(
            4e-3 * np.linalg.norm(state[0:3] - obs[12:15].astype(np.float64))
            + 2e-4 * np.linalg.norm(quaternion_to_euler(state[6:10, None])[:, 0])
            + 3e-4 * np.linalg.norm(state[10:13])
            + 5e-4 * np.linalg.norm(state[3:6])
        )
        assert reward == pytest.approx(expected, rel=1e-6)


def test_hover_action_keeps_the_quadrotor_near_its_start() -> None:
    """At the hover command the only motion is the small random start velocity and tilt."""
    env = QuadrotorEnv()
    obs, _ = env.reset(seed=SEED)
    action = np.full(4, HOVER_ACTION, dtype=np.float32)
    for _ in range(40):
        new_obs, *_ = env.step(action)
    assert np.linalg.norm(new_obs[0:3] - obs[0:3]) < 0.05


@pytest.mark.parametrize("terminate_on_collision", [False, True])
def test_ground_contact_sets_the_collision_flag(terminate_on_collision: bool) -> None:
    env = QuadrotorEnv(terminate_on_collision=terminate_on_collision)
    env.reset(seed=SEED)
    off = np.full(4, -1.0, dtype=np.float32)
    steps = 0
    obs = np.zeros(16, dtype=np.float32)
    while obs[15] != 1.0:
        assert steps < 400, "the quadrotor never reached the ground with its rotors off"
        obs, reward, terminated, truncated, info = env.step(off)
        steps += 1
        assert terminated == (terminate_on_collision and bool(obs[15]))
    assert steps > 50  # about 0.45 s of fall from 1 m, plus the motors' spin-down
    assert obs[2] == 0.0
    assert terminated is terminate_on_collision
    assert not truncated
    assert reward < 0.0
    if not terminate_on_collision:
        # It stays down, flagged, while the rotors stay off ...
        for _ in range(10):
            obs, *_ = env.step(off)
            assert obs[15] == 1.0
            assert obs[2] == 0.0
        # ... and can take off again at full thrust.
        for _ in range(100):
            obs, *_ = env.step(np.ones(4, dtype=np.float32))
        assert obs[15] == 0.0
        assert obs[2] > 0.0


def test_actions_outside_the_box_are_clipped() -> None:
    clipped, wild = QuadrotorEnv(), QuadrotorEnv()
    clipped.reset(seed=SEED)
    wild.reset(seed=SEED)
    np.testing.assert_array_equal(
        clipped.step(np.array([1.0, -1.0, 1.0, 0.2], dtype=np.float32))[0],
        wild.step(np.array([7.0, -3.0, 1.5, 0.2], dtype=np.float32))[0],
    )


def test_step_before_reset_is_an_error() -> None:
    with pytest.raises(ResetNeeded, match="before reset"):
        QuadrotorEnv().step(np.zeros(4, dtype=np.float32))


def test_wrong_action_shape_is_an_error() -> None:
    env = QuadrotorEnv()
    env.reset(seed=SEED)
    with pytest.raises(ValueError, match=r"action must have shape \(4,\), got shape \(3,\)"):
        env.step(np.zeros(3, dtype=np.float32))


def test_bad_goal_box_is_an_error() -> None:
    with pytest.raises(ValueError, match="goal_low must be 3 finite numbers"):
        QuadrotorEnv(goal_low=(0.0, 0.0))
    with pytest.raises(ValueError, match="must not exceed goal_high"):
        QuadrotorEnv(goal_low=(2.0, 0.0, 0.0), goal_high=(1.0, 1.0, 1.0))


def test_custom_goal_box_is_used() -> None:
    env = QuadrotorEnv(goal_low=(3.0, 3.0, 3.0), goal_high=(3.0, 3.0, 3.0))
    obs, _ = env.reset(seed=SEED)
    np.testing.assert_array_equal(obs[12:15], 3.0)


def test_render_modes_are_rejected() -> None:
    with pytest.raises(ValueError, match="render_mode must be None, got 'human'"):
        QuadrotorEnv(render_mode="human")


def test_reimport_does_not_register_twice() -> None:
    import importlib

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importlib.reload(stlreward.envs)
    assert ENV_ID in gym.registry


def test_importing_stlreward_does_not_import_gymnasium() -> None:
    code = "import sys, stlreward; assert 'gymnasium' not in sys.modules, 'gymnasium imported'"
    repository_root = Path(__file__).resolve().parents[2]
    subprocess.run([sys.executable, "-c", code], check=True, cwd=repository_root)
