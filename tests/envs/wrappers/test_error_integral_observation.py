"""ErrorIntegralObservation: the integral of the offset near the goal, per episode."""

from __future__ import annotations

import numpy as np
import pytest

from stlreward.envs import QuadrotorEnv, QuadrotorVectorEnv
from stlreward.envs.wrappers import ErrorIntegralObservation, HoverCentredAction
from stlreward.envs.wrappers import vector as vw
from stlreward.errors import EnvError

from .utils import SEED, place


def test_the_integral_sums_the_offset_near_the_goal_clips_and_restarts() -> None:
    """Hovering still 0.1 m below its goal, inside the radius 0.15 m: the z integral grows by
    0.1 m × 5 ms a step up to the clip 0.15 m s; an episode's end resets it; far away (the
    other sub-env, 1 m off) it stays 0."""
    base = QuadrotorVectorEnv(2, terminate_on_collision=True)
    envs = vw.ErrorIntegralObservation(vw.HoverCentredAction(base, 0.3), radius=0.15)
    obs, _ = envs.reset(seed=SEED)
    np.testing.assert_array_equal(obs[:, -3:], 0.0)
    place(envs, [[0.0, 0.0, 1.0]] * 2, [[0.0, 0.0, 1.1], [0.0, 0.0, 2.0]])
    for k in range(1, 401):
        obs, *_ = envs.step(np.zeros((2, 4), dtype=np.float32))  # hover: it stays put
        np.testing.assert_allclose(obs[0, -3:], [0.0, 0.0, min(0.1 * 0.005 * k, 0.15)], atol=1e-4)
        np.testing.assert_array_equal(obs[1, -3:], 0.0)
        assert envs.single_observation_space.contains(obs[0])
    base._batch.state[2, 0] = -1.0  # underground: a crash ends the episode, the next step resets
    envs.step(np.zeros((2, 4), dtype=np.float32))
    obs, *_ = envs.step(np.zeros((2, 4), dtype=np.float32))
    np.testing.assert_array_equal(obs[0, -3:], 0.0)
    assert obs[1, -1] == 0.0


def test_the_single_env_integral_restarts_on_reset() -> None:
    env = ErrorIntegralObservation(HoverCentredAction(QuadrotorEnv(), 0.3), radius=0.15)
    env.reset(seed=SEED)
    batch = env.unwrapped._batch
    batch.goal[:, 0] = batch.state[0:3, 0] + [0.0, 0.0, 0.1]
    for _ in range(20):
        obs, *_ = env.step(np.zeros(4, dtype=np.float32))
    assert obs[-1] > 0.005
    obs, _ = env.reset(seed=SEED)
    np.testing.assert_array_equal(obs[-3:], 0.0)


def test_the_heading_frame_bound_covers_a_turned_clip() -> None:
    envs = vw.ErrorIntegralObservation(QuadrotorVectorEnv(1), radius=0.1, frame="heading")
    np.testing.assert_allclose(envs.single_observation_space.high[-3:], 0.1 * np.sqrt(2))


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan")])
def test_non_positive_radii_are_errors(radius: float) -> None:
    with pytest.raises(EnvError, match="radius must be a positive"):
        ErrorIntegralObservation(QuadrotorEnv(), radius)
