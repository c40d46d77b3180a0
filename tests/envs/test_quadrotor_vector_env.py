"""The batched QuadrotorVectorEnv against N single envs (SyncVectorEnv of QuadrotorEnv)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from stlreward.envs import QuadrotorVectorEnv

from .utils import ENV_ID, SEED


def make_pair(
    num_envs: int, mode: AutoresetMode, max_episode_steps: int
) -> tuple[gym.vector.VectorEnv, gym.vector.VectorEnv]:
    kwargs = {"max_episode_steps": max_episode_steps, "terminate_on_collision": True}
    batched = gym.make_vec(
        ENV_ID,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode=mode,
        **kwargs,
    )
    looped = gym.make_vec(
        ENV_ID,
        num_envs=num_envs,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        **kwargs,
    )
    return batched, looped


def scripted_actions(num_envs: int, steps: int) -> np.ndarray:
    """Random actions, except that sub-env 0 cuts its rotors so that it crashes and resets."""
    actions = np.random.default_rng(7).uniform(-1, 1, size=(steps, num_envs, 4))
    actions[:, 0, :] = -1.0
    return actions.astype(np.float32)


def assert_infos_equal(batched: dict, looped: dict) -> None:
    for key in ("distance_to_goal", "rotor_speed"):
        np.testing.assert_array_equal(batched[f"_{key}"], looped[f"_{key}"])
        np.testing.assert_allclose(batched[key], looped[key], rtol=1e-9)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("num_envs", [1, 3])
def test_vector_env_equals_single_envs_stepped_alike(mode: AutoresetMode, num_envs: int) -> None:
    batched, looped = make_pair(num_envs, mode, max_episode_steps=60)
    assert isinstance(batched.unwrapped, QuadrotorVectorEnv)
    assert isinstance(looped, SyncVectorEnv)
    assert batched.metadata["autoreset_mode"] == mode
    assert batched.single_observation_space == looped.single_observation_space
    assert batched.single_action_space == looped.single_action_space
    assert batched.observation_space == looped.observation_space

    obs_b, info_b = batched.reset(seed=SEED)
    obs_l, info_l = looped.reset(seed=SEED)
    np.testing.assert_array_equal(obs_b, obs_l)
    assert_infos_equal(info_b, info_l)
    assert batched.np_random_seed == looped.np_random_seed

    ends = 0
    for actions in scripted_actions(num_envs, 200):
        obs_b, rew_b, term_b, trunc_b, info_b = batched.step(actions)
        obs_l, rew_l, term_l, trunc_l, info_l = looped.step(actions)
        # Elementwise arithmetic is exact whatever N is; the libm calls behind the Euler
        # angles may differ in the last bit between array lengths, hence the tolerances.
        np.testing.assert_allclose(obs_b, obs_l, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(rew_b, rew_l, rtol=1e-9)
        np.testing.assert_array_equal(term_b, term_l)
        np.testing.assert_array_equal(trunc_b, trunc_l)
        assert_infos_equal(info_b, info_l)
        if mode == AutoresetMode.SAME_STEP and "final_obs" in info_l:
            np.testing.assert_array_equal(info_b["_final_obs"], info_l["_final_obs"])
            for i in np.flatnonzero(info_l["_final_obs"]):
                np.testing.assert_allclose(
                    info_b["final_obs"][i], info_l["final_obs"][i], rtol=1e-6, atol=1e-7
                )
                assert info_b["final_info"]["distance_to_goal"][i] == pytest.approx(
                    info_l["final_info"]["distance_to_goal"][i], rel=1e-9
                )
        ends += int(np.sum(term_b | trunc_b))
    # Both a crash (sub-env 0) and time limits (every 60 steps) happened and were autoreset.
    assert ends >= 3


def test_next_step_autoreset_returns_zero_reward_and_a_fresh_start() -> None:
    envs = QuadrotorVectorEnv(2, max_episode_steps=3)
    envs.reset(seed=SEED)
    hover = np.zeros((2, 4), dtype=np.float32)
    for _ in range(3):
        obs, rewards, terminated, truncated, _ = envs.step(hover)
    np.testing.assert_array_equal(truncated, True)
    obs, rewards, terminated, truncated, _ = envs.step(hover)
    np.testing.assert_array_equal(rewards, 0.0)
    np.testing.assert_array_equal(truncated, False)
    assert np.all(np.abs(obs[:, 0:2]) <= 0.1)


def test_seed_none_keeps_the_generators() -> None:
    envs = QuadrotorVectorEnv(2)
    first, _ = envs.reset(seed=SEED)
    second, _ = envs.reset()
    assert not np.array_equal(first[:, 12:15], second[:, 12:15])
    again, _ = envs.reset(seed=SEED)
    np.testing.assert_array_equal(first, again)


def test_seed_list_must_match_num_envs() -> None:
    with pytest.raises(ValueError, match=r"one entry per sub-env \(3\), got 2"):
        QuadrotorVectorEnv(3).reset(seed=[1, 2])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_envs": 0}, "num_envs must be a positive integer, got 0"),
        ({"max_episode_steps": 0}, "max_episode_steps must be a positive integer, got 0"),
        ({"autoreset_mode": "Sometimes"}, "autoreset_mode must be 'NextStep' or 'SameStep'"),
        ({"autoreset_mode": AutoresetMode.DISABLED}, "must be NEXT_STEP or SAME_STEP"),
    ],
)
def test_bad_arguments_are_errors(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        QuadrotorVectorEnv(**kwargs)


def test_wrong_actions_shape_is_an_error() -> None:
    envs = QuadrotorVectorEnv(3)
    envs.reset(seed=SEED)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 4\), got shape \(4,\)"):
        envs.step(np.zeros(4, dtype=np.float32))


def test_quaternions_stay_unit_in_a_long_vector_run() -> None:
    envs = QuadrotorVectorEnv(16, max_episode_steps=10_000)
    envs.reset(seed=SEED)
    rng = np.random.default_rng(5)
    for _ in range(3000):
        envs.step(rng.uniform(-1, 1, size=(16, 4)).astype(np.float32))
        norms = np.linalg.norm(envs.state[:, 6:10], axis=1)
        np.testing.assert_allclose(norms, 1.0, rtol=0, atol=1e-14)
    assert np.all(np.isfinite(envs.state))
