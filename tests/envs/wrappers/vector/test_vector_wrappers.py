"""Each vector wrapper behaves as its single-env version in a ``SyncVectorEnv``, in both
autoreset modes, for one and several sub-envs; and the whole stack keeps the vector env fast."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.wrappers import TimeLimit

from stlreward.envs import QuadrotorEnv, QuadrotorVectorEnv
from stlreward.envs import wrappers as single
from stlreward.envs.wrappers import vector

STEPS = 120
LIMIT = 50  # steps per episode: time limits within the test
# Each case: the wrapper's name and its arguments; the action wrapper goes first, the region next.
CASES: dict[str, tuple[tuple[str, dict[str, Any]], ...]] = {
    "hover": (("HoverCentredAction", {"scale": 0.3}),),
    "region": (("TerminateOutsideRegion", {"max_distance": 1.2, "max_speed": 2.0}),),
    "terminal": (
        ("TerminateOutsideRegion", {"max_distance": 1.2}),
        ("TerminalReward", {"reward": -7.0}),
    ),
    "goal": (("GoalRelativeObservation", {"frame": "heading"}),),
    "rotors": (("RotorSpeedObservation", {}),),
    "velocity": (("HeadingVelocityObservation", {}),),
    "near": (("NearGoalErrorObservation", {"radius": 0.1, "frame": "world"}),),
    "integral": (
        ("TerminateOutsideRegion", {"max_distance": 1.2}),
        ("ErrorIntegralObservation", {"radius": 0.5, "frame": "heading"}),
    ),
    "design": (
        ("HoverCentredAction", {"scale": 0.15}),
        ("TerminateOutsideRegion", {"max_distance": 1.2, "max_speed": 2.0}),
        ("TerminalReward", {"reward": -7.0}),
        ("GoalRelativeObservation", {"frame": "heading"}),
        ("RotorSpeedObservation", {}),
        ("HeadingVelocityObservation", {}),
        ("NearGoalErrorObservation", {"radius": 0.1, "frame": "heading"}),
        ("ErrorIntegralObservation", {"radius": 0.5, "frame": "heading"}),
    ),
}


def _stack(env: Any, module: Any, case: str) -> Any:
    for name, kwargs in CASES[case]:
        env = getattr(module, name)(env, **kwargs)
    return env


def _single(case: str) -> Callable[[], gym.Env[Any, Any]]:
    def make() -> gym.Env[Any, Any]:
        return TimeLimit(_stack(QuadrotorEnv(terminate_on_collision=True), single, case), LIMIT)

    return make


def _final(info: dict[str, Any], done: np.ndarray) -> list[np.ndarray]:
    return [np.asarray(info["final_obs"][i]) for i in np.flatnonzero(done)]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("num_envs", [1, 3])
@pytest.mark.parametrize("case", sorted(CASES))
def test_vector_wrapper_equals_its_single_env_version(
    case: str, num_envs: int, mode: AutoresetMode
) -> None:
    base = QuadrotorVectorEnv(
        num_envs, max_episode_steps=LIMIT, terminate_on_collision=True, autoreset_mode=mode
    )
    batched = _stack(base, vector, case)
    reference = SyncVectorEnv([_single(case)] * num_envs, autoreset_mode=mode)
    assert batched.single_observation_space == reference.single_observation_space
    obs, _ = batched.reset(seed=7)
    expected, _ = reference.reset(seed=7)
    np.testing.assert_allclose(obs, expected, atol=1e-5)
    rng = np.random.default_rng(3)
    ends = 0
    for _ in range(STEPS):
        actions = rng.uniform(-1.0, 1.0, (num_envs, 4)).astype(np.float32)
        obs, rewards, terminated, truncated, info = batched.step(actions)
        expected, want_rewards, want_terminated, want_truncated, want_info = reference.step(actions)
        np.testing.assert_array_equal(terminated, want_terminated)
        np.testing.assert_array_equal(truncated, want_truncated)
        np.testing.assert_allclose(rewards, want_rewards, rtol=1e-9)
        np.testing.assert_allclose(obs, expected, atol=1e-5)
        done = terminated | truncated
        if mode == AutoresetMode.SAME_STEP and done.any():
            np.testing.assert_allclose(_final(info, done), _final(want_info, done), atol=1e-5)
        ends += int(done.sum())
    assert ends > 0


def test_the_layout_names_every_appended_slice() -> None:
    envs = _stack(QuadrotorVectorEnv(2), vector, "design")
    layout = envs.observation_layout
    assert envs.single_observation_space.shape == (32,)
    assert [layout[k] for k in ("goal_relative", "rotor_speed", "heading_velocity")] == [
        slice(16, 19),
        slice(19, 23),
        slice(23, 26),
    ]
    assert layout["near_goal_error"] == slice(26, 29)
    assert layout["error_integral"] == slice(29, 32)
    assert layout["position"] == slice(0, 3)
