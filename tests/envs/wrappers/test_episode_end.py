"""TerminateOutsideRegion and TerminalReward: where an episode ends and what its end pays."""

from __future__ import annotations

import numpy as np
import pytest

from stlreward.envs import QuadrotorEnv, QuadrotorVectorEnv
from stlreward.envs.quadrotor_v0 import worst_step_reward
from stlreward.envs.wrappers import TerminalReward, TerminateOutsideRegion
from stlreward.envs.wrappers import vector as vector_wrappers
from stlreward.errors import EnvError

from .utils import SEED


def test_leaving_the_region_terminates() -> None:
    env = TerminateOutsideRegion(QuadrotorEnv(), max_distance=2.0, max_speed=5.0)
    env.reset(seed=SEED)
    terminated, steps = False, 0
    while not terminated:  # full thrust: straight up, away from every goal
        _, _, terminated, _, info = env.step(np.ones(4, dtype=np.float32))
        steps += 1
        assert steps < 1000
    speed = float(np.linalg.norm(info["state"][3:6]))
    assert info["distance_to_goal"] > 2.0 or speed > 5.0
    assert info["distance_to_goal"] <= 2.0 + 0.05  # ended at once
    assert speed <= 5.0 + 0.1


@pytest.mark.parametrize("bound", ["max_distance", "max_speed"])
def test_each_bound_alone_terminates(bound: str) -> None:
    env = TerminateOutsideRegion(QuadrotorEnv(), **{bound: 0.5})
    env.reset(seed=SEED)
    assert any(env.step(np.ones(4, dtype=np.float32))[2] for _ in range(300))


def test_inside_the_region_nothing_ends() -> None:
    env = TerminateOutsideRegion(QuadrotorEnv(), max_distance=100.0, max_speed=100.0)
    env.reset(seed=SEED)
    assert not any(env.step(np.ones(4, dtype=np.float32))[2] for _ in range(100))


def test_worst_step_reward_bounds_reward_6_inside_the_region() -> None:
    envs = vector_wrappers.TerminateOutsideRegion(QuadrotorVectorEnv(64), 2.0, 5.0)
    envs.reset(seed=SEED)
    rng = np.random.default_rng(0)
    lowest = 0.0
    for _ in range(400):  # random motor commands tumble the quadrotors: rewards far below hover
        _, reward, terminated, _, _ = envs.step(rng.uniform(-1, 1, (64, 4)).astype(np.float32))
        lowest = min(lowest, float(reward[~terminated].min(initial=0.0)))
    assert worst_step_reward(2.0, 5.0) < lowest < 0.0


def test_a_terminating_step_pays_the_terminal_reward_and_no_other() -> None:
    env = TerminateOutsideRegion(QuadrotorEnv(), max_distance=2.0)
    env = TerminalReward(env, reward=-3.0)
    env.reset(seed=SEED)
    rewards, terminated = [], False
    while not terminated:
        _, reward, terminated, _, _ = env.step(np.ones(4, dtype=np.float32))
        rewards.append(reward)
    assert rewards[-1] == -3.0
    assert all(-3.0 < r < 0 for r in rewards[:-1])


def test_truncated_steps_keep_their_reward() -> None:
    env = TerminalReward(QuadrotorEnv(), reward=-3.0)
    env.reset(seed=SEED)
    _, reward, terminated, _, _ = env.step(np.zeros(4, dtype=np.float32))
    assert not terminated
    assert -3.0 < float(reward) < 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_distance": -1.0}, "max_distance must be"),
        ({"max_speed": float("inf")}, "max_speed must be"),
        ({}, "needs max_distance, max_speed or both"),
    ],
)
def test_bad_bounds_are_errors(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(EnvError, match=message):
        TerminateOutsideRegion(QuadrotorEnv(), **kwargs)


@pytest.mark.parametrize("reward", [float("nan"), float("-inf")])
def test_non_finite_terminal_rewards_are_errors(reward: float) -> None:
    with pytest.raises(EnvError, match="reward must be a finite number"):
        TerminalReward(QuadrotorEnv(), reward)
