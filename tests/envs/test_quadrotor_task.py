"""TaskOptions of stlreward/Quadrotor-v0: hover-band actions, bounded region, terminal reward,
extended observation."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from stlreward.envs import CRAZYFLIE_2, QuadrotorEnv, QuadrotorVectorEnv
from stlreward.envs._dynamics import quaternion_to_euler
from stlreward.envs.quadrotor_v0 import (
    EXTENDED_OBS_DIM,
    TaskOptions,
    action_for_rotor_speed,
    worst_step_reward,
)
from stlreward.errors import EnvError

from .utils import SEED

HOVER = CRAZYFLIE_2.hover_rotor_speed
DESIGN = TaskOptions(
    action_scale=0.3,
    max_distance=2.0,
    max_speed=5.0,
    terminal_reward=-3.0,
    extended_observation=True,
)


def settle_rotors(env: QuadrotorEnv, action: np.ndarray, steps: int = 200) -> np.ndarray:
    """Hold ``action`` long enough for the first-order motors to reach its speed."""
    for _ in range(steps):
        env.step(action)
    return env.state[13:17]


def test_check_env_passes_with_the_learning_design() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(QuadrotorEnv(task=DESIGN), skip_render_check=True)


@pytest.mark.parametrize(
    ("action", "speed"), [(0.0, HOVER), (1.0, 1.3 * HOVER), (-1.0, 0.7 * HOVER)]
)
def test_hover_band_maps_actions_around_hover(action: float, speed: float) -> None:
    env = QuadrotorEnv(task=TaskOptions(action_scale=0.3))
    env.reset(seed=SEED)
    rotor = settle_rotors(env, np.full(4, action, dtype=np.float32), steps=60)
    # 60 steps = 5 motor time constants: within e^-5 of the command
    np.testing.assert_allclose(rotor, speed, rtol=0.01 * abs(speed - HOVER) / HOVER + 1e-6)


@settings(max_examples=25, deadline=None)
@given(
    speed=st.floats(0.7 * HOVER, 1.3 * HOVER),
    scale=st.one_of(st.none(), st.floats(0.3, 1.0)),
)
def test_action_for_rotor_speed_inverts_the_env_mapping(speed: float, scale: float | None) -> None:
    task = TaskOptions(action_scale=scale)
    action = np.full((1, 4), float(action_for_rotor_speed(np.array(speed), task)))
    envs = QuadrotorVectorEnv(1, task=task)
    envs.reset(seed=SEED)
    np.testing.assert_allclose(envs._batch.rotor_command(action), speed, rtol=1e-9)


def test_extended_observation_appends_relative_goal_and_rotor_speeds() -> None:
    env = QuadrotorEnv(task=TaskOptions(extended_observation=True))
    obs, _ = env.reset(seed=SEED)
    assert obs.shape == (EXTENDED_OBS_DIM,) and env.observation_space.contains(obs)  # noqa: PT018
    np.testing.assert_allclose(obs[16:19], obs[12:15] - obs[0:3], atol=1e-6)
    np.testing.assert_allclose(obs[19:23], 0.0, atol=1e-6)  # rotors start at hover speed
    obs, *_ = env.step(np.full(4, 1.0, dtype=np.float32))
    np.testing.assert_allclose(obs[19:23], env.state[13:17] / HOVER - 1, rtol=1e-6)
    assert (obs[19:23] > 0).all()


def test_the_error_integral_sums_the_offset_near_the_goal_clips_and_restarts() -> None:
    """Hovering still 0.1 m below its goal, inside the radius 0.15 m: the z integral grows by
    0.1 m × 5 ms a step up to the clip 0.15 m s; an episode's end resets it; far away (the
    other sub-env, 1 m off) it stays 0."""
    task = TaskOptions(action_scale=0.3, extended_observation=True, error_integral=0.15)
    envs = QuadrotorVectorEnv(2, terminate_on_collision=True, task=task)
    obs, _ = envs.reset(seed=SEED)
    assert obs.shape == (2, EXTENDED_OBS_DIM + 3)
    np.testing.assert_array_equal(obs[:, -3:], 0.0)
    batch = envs._batch
    batch.state[:, :] = 0.0
    batch.state[6, :] = 1.0  # the identity quaternion (w, x, y, z)
    batch.state[13:17, :] = HOVER
    batch.goal[:, :] = np.array([[0.0, 0.0], [0.0, 0.0], [1.1, 2.0]])
    batch.state[0:3, :] = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    for k in range(1, 401):
        obs, *_ = envs.step(np.zeros((2, 4), dtype=np.float32))  # hover: it stays put
        np.testing.assert_allclose(obs[0, -3:], [0.0, 0.0, min(0.1 * 0.005 * k, 0.15)], atol=1e-4)
        np.testing.assert_array_equal(obs[1, -3:], 0.0)
        assert envs.single_observation_space.contains(obs[0])
    batch.state[2, 0] = -1.0  # underground: a crash ends the episode and the next step resets
    envs.step(np.zeros((2, 4), dtype=np.float32))
    obs, *_ = envs.step(np.zeros((2, 4), dtype=np.float32))
    np.testing.assert_array_equal(obs[0, -3:], 0.0)


def test_the_near_goal_error_is_the_offset_over_the_radius_clipped_before_the_integral() -> None:
    """With both extras, the near-goal error comes first: (g - x) / r inside the radius, +-1
    beyond it, and the error integral keeps the last three columns."""
    task = TaskOptions(
        action_scale=0.3, extended_observation=True, near_goal_error=0.1, error_integral=0.15
    )
    assert task.obs_dim == EXTENDED_OBS_DIM + 6
    envs = QuadrotorVectorEnv(2, task=task)
    envs.reset(seed=SEED)
    batch = envs._batch
    batch.goal[:, :] = np.array([[0.03, 2.0], [-0.05, 0.0], [1.0, -3.0]])
    batch.state[0:3, :] = np.array([[0.0, 0.0], [0.0, 0.0], [1.02, 0.0]])
    obs = batch.observations()
    fine = obs[:, EXTENDED_OBS_DIM : EXTENDED_OBS_DIM + 3]
    np.testing.assert_allclose(fine, [[0.3, -0.5, -0.2], [1.0, 0.0, -1.0]], atol=1e-6)
    np.testing.assert_array_equal(obs[:, -3:], 0.0)
    assert envs.single_observation_space.contains(obs[0])


HEADING = TaskOptions(
    action_scale=0.3,
    extended_observation=True,
    near_goal_error=0.1,
    error_integral=0.15,
    heading_frame=True,
)


def test_the_heading_frame_turns_the_appended_vectors_by_the_yaw() -> None:
    """Nose along +y (yaw 90 deg): a goal 2 cm along +x lies to the right (heading y -0.02), a
    velocity along +y is forward; heights stay; the paper's 16 values keep the world frame."""
    assert HEADING.obs_dim == EXTENDED_OBS_DIM + 9
    envs = QuadrotorVectorEnv(1, task=HEADING)
    envs.reset(seed=SEED)
    batch = envs._batch
    batch.state[0:3, 0], batch.goal[:, 0] = [0.0, 0.0, 1.0], [0.02, 0.0, 1.03]
    batch.state[3:6, 0] = [0.0, 0.5, 0.1]
    batch.state[6:10, 0] = [np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)]
    batch.euler = quaternion_to_euler(batch.state[6:10])
    batch.error_integral[:, 0] = [0.01, 0.0, -0.002]
    obs = batch.observations()[0]
    np.testing.assert_allclose(obs[5], np.pi / 2, atol=1e-6)
    np.testing.assert_allclose(obs[6:9], [0.0, 0.5, 0.1], atol=1e-6)  # world frame, as before
    np.testing.assert_allclose(obs[16:19], [0.0, -0.02, 0.03], atol=1e-6)
    np.testing.assert_allclose(obs[23:26], [0.5, 0.0, 0.1], atol=1e-6)  # velocity: forward
    np.testing.assert_allclose(obs[26:29], [0.0, -0.2, 0.3], atol=1e-6)  # near-goal error
    np.testing.assert_allclose(obs[29:32], [0.0, -0.01, -0.002], atol=1e-6)  # integral, last
    assert envs.single_observation_space.contains(obs)


@settings(max_examples=25, deadline=None)
@given(turn=st.floats(-np.pi, np.pi), seed=st.integers(0, 2**16))
def test_heading_frame_values_do_not_change_when_the_whole_scene_turns_about_z(
    turn: float, seed: int
) -> None:
    """The same flight seen from a room turned by ``turn`` about z (position, goal, velocity,
    attitude and error integral turned; body rates are body-frame): every heading-frame value
    is the same, so a policy that reads them acts the same whatever its heading."""
    envs = QuadrotorVectorEnv(2, task=HEADING)
    envs.reset(seed=[seed, seed])
    batch = envs._batch
    rng = np.random.default_rng(seed)
    batch.error_integral[:, :] = rng.uniform(-0.1, 0.1, (3, 1))
    batch.goal[:, :] = batch.state[0:3, :1] + rng.uniform(-0.2, 0.2, (3, 1))
    c, s = np.cos(turn), np.sin(turn)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    for rows in (slice(0, 3), slice(3, 6)):
        batch.state[rows, 1] = rotation @ batch.state[rows, 0]
    batch.goal[:, 1] = rotation @ batch.goal[:, 0]
    batch.error_integral[:, 1] = rotation @ batch.error_integral[:, 0]
    w, x, y, z = batch.state[6:10, 0]  # (cos t/2, 0, 0, sin t/2) times the attitude
    hc, hs = np.cos(turn / 2), np.sin(turn / 2)
    batch.state[6:10, 1] = [hc * w - hs * z, hc * x - hs * y, hc * y + hs * x, hc * z + hs * w]
    batch.euler = quaternion_to_euler(batch.state[6:10])
    obs = batch.observations()
    heading = [3, 4, *range(9, 12), *range(16, 32)]  # roll, pitch, body rates, appended values
    np.testing.assert_allclose(obs[1, heading], obs[0, heading], atol=2e-5)


def test_leaving_the_region_terminates_with_the_terminal_reward() -> None:
    env = QuadrotorEnv(task=DESIGN)
    env.reset(seed=SEED)
    rewards, terminated, steps = [], False, 0
    while not terminated:  # full thrust: straight up, away from every goal
        _, reward, terminated, _, info = env.step(np.ones(4, dtype=np.float32))
        rewards.append(reward)
        steps += 1
        assert steps < 1000
    assert info["distance_to_goal"] > 2.0 or np.linalg.norm(env.state[3:6]) > 5.0
    assert rewards[-1] == -3.0
    assert all(r > -3.0 for r in rewards[:-1])


@pytest.mark.parametrize("bound", ["max_distance", "max_speed"])
def test_each_bound_alone_terminates(bound: str) -> None:
    env = QuadrotorEnv(task=TaskOptions(**{bound: 0.5}))
    env.reset(seed=SEED)
    ended = [env.step(np.ones(4, dtype=np.float32))[2] for _ in range(300)]
    assert any(ended)


def test_worst_step_reward_bounds_reward_6_inside_the_region() -> None:
    envs = QuadrotorVectorEnv(64, task=TaskOptions(max_distance=2.0, max_speed=5.0))
    envs.reset(seed=SEED)
    rng = np.random.default_rng(0)
    worst = worst_step_reward(2.0, 5.0)
    lowest = 0.0
    for _ in range(400):  # random motor commands tumble the quadrotors: rewards far below hover
        _, reward, terminated, _, _ = envs.step(rng.uniform(-1, 1, (64, 4)).astype(np.float32))
        lowest = min(lowest, float(reward[~terminated].min(initial=0.0)))
    assert worst < lowest < 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"action_scale": 0.0}, "action_scale"),
        ({"action_scale": 1.5}, "action_scale"),
        ({"max_distance": -1.0}, "max_distance"),
        ({"max_speed": float("inf")}, "max_speed"),
        ({"terminal_reward": float("nan")}, "terminal_reward"),
        ({"error_integral": 0.0}, "error_integral"),
        ({"near_goal_error": -0.1}, "near_goal_error"),
        ({"heading_frame": True}, "heading_frame needs extended_observation"),
    ],
)
def test_bad_task_options_are_errors(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        TaskOptions(**kwargs)


def test_goal_scale_brings_goals_nearer_the_start_with_the_same_draws() -> None:
    """A curriculum's goal_scale s puts each goal at start + s (drawn goal - start): the same
    random draws, so every episode is a shrunken copy of its full-scale one."""
    full, near = QuadrotorVectorEnv(4), QuadrotorVectorEnv(4)
    near.goal_scale = 0.25
    obs_full, _ = full.reset(seed=3)
    obs_near, _ = near.reset(seed=3)
    start = obs_full[:, 0:3].astype(np.float64)
    np.testing.assert_array_equal(obs_near[:, 0:3], obs_full[:, 0:3])  # same starts
    expected = start + 0.25 * (obs_full[:, 12:15] - start)
    np.testing.assert_allclose(obs_near[:, 12:15], expected, atol=1e-6)
    assert near.goal_scale == 0.25
    with pytest.raises(EnvError, match="goal_scale must be in"):
        near.goal_scale = 0.0


def test_near_goal_episodes_are_a_share_of_small_copies_of_their_offsets() -> None:
    """A share p of near-goal episodes at scale 0.1: about p of 2 000 goals lie within 0.1 of
    the largest offset (1.75 m) of their start, the starts are the same draws; share 1 puts
    every goal there; share 0 draws what an env without the option draws."""
    plain, mixed, every = (QuadrotorVectorEnv(2000) for _ in range(3))
    mixed.near_goal_share, mixed.near_goal_scale = 0.3, 0.1
    every.near_goal_share, every.near_goal_scale = 1.0, 0.1
    obs_plain, obs_mixed, obs_every = (env.reset(seed=5)[0] for env in (plain, mixed, every))
    np.testing.assert_array_equal(obs_mixed[:, 0:3], obs_plain[:, 0:3])

    def near(obs: np.ndarray) -> np.ndarray:
        return np.linalg.norm(obs[:, 12:15] - obs[:, 0:3], axis=1) < 0.175

    assert near(obs_every).all()
    assert 0.25 < near(obs_mixed).mean() < 0.36
    assert near(obs_plain).mean() < 0.02  # full-size goals are rarely that near
    off = QuadrotorVectorEnv(8)
    off.near_goal_share = 0.0
    np.testing.assert_array_equal(off.reset(seed=5)[0], QuadrotorVectorEnv(8).reset(seed=5)[0])
    with pytest.raises(EnvError, match="near_goal_share must be in"):
        mixed.near_goal_share = 1.5
    with pytest.raises(EnvError, match="near_goal_scale must be in"):
        mixed.near_goal_scale = 0.0
