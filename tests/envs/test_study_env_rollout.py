"""The quadrotor study's training env gives the recorded rollouts, to the bit.

``study_env_rollouts.npz`` holds, per step, a SHA-256 digest of everything the learner receives
from the env (observations, rewards, terminations, truncations, and the final observations of the
sub-envs that ended) for 64 sub-envs seeded 0 … 63 under fixed random actions, in two configs:
the learning design's ``[env]`` section and the paper's literal env (the default ``[env]``).
Each digest covers that step alone, so a failure names the first step that differs.

Half the sub-envs get fixed random actions across the whole range, which end their episodes
(crashes, the region's bound) and exercise the autoreset; the other half are flown by the
reference controller with fixed noise added, so that they reach the 1000-step time limit.

To record the fixture again (only for a deliberate change of behaviour, which is a new env
version): ``python -m tests.envs.test_study_env_rollout``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from stlreward.envs import CRAZYFLIE_2
from stlreward.envs.controllers import GeometricController

FIXTURE = Path(__file__).with_name("study_env_rollouts.npz")
NUM_ENVS = 64
STEPS = 1100
CONFIGS = ("design", "literal")


def study_env(config: str) -> Any:
    """The study's training env of ``NUM_ENVS`` sub-envs for the learning design's ``[env]``
    section or the default one (the paper's literal env)."""
    from stlreward.studies.quadrotor import EnvConfig, learning_design, vector_env

    design = learning_design()
    env = design.env if config == "design" else EnvConfig()
    return vector_env(NUM_ENVS, env, design.learner.ppo.gamma)


def _noise() -> NDArray[np.float64]:
    """Fixed noise, shape ``(STEPS, NUM_ENVS, 4)``: the first half of the sub-envs' whole
    actions, the second half's small offsets from the controller's actions."""
    rng = np.random.default_rng(20240531)
    wide = rng.uniform(-1.0, 1.0, size=(STEPS, NUM_ENVS // 2, 4))
    narrow = rng.uniform(-0.05, 0.05, size=(STEPS, NUM_ENVS - NUM_ENVS // 2, 4))
    return np.concatenate([wide, narrow], axis=1)


def _actions(config: str, obs: NDArray[np.float32], noise: NDArray[np.float64]) -> NDArray[Any]:
    """The step's actions: the noise, plus the controller's for the second half. The action
    mappings are written out here (the design's hover band of 0.15, the paper's whole range)
    so that the test does not depend on how the package names them."""
    speed = GeometricController().rotor_speeds(obs)
    if config == "design":
        control = (speed / CRAZYFLIE_2.hover_rotor_speed - 1.0) / 0.15
    else:
        control = speed / (0.5 * CRAZYFLIE_2.max_rotor_speed) - 1.0
    control[: NUM_ENVS // 2] = 0.0
    return np.clip(control + noise, -1.0, 1.0).astype(np.float32)


def rollout_digests(
    config: str, make_env: Callable[[str], Any] = study_env
) -> tuple[NDArray[np.uint8], NDArray[np.int64]]:
    """Per step the SHA-256 digest of the step's outputs, shape ``(STEPS + 1, 32)`` (row 0: the
    reset), and the numbers of terminations and truncations, shape ``(2,)``."""
    envs = make_env(config)
    obs, _ = envs.reset(seed=list(range(NUM_ENVS)))
    digests = [hashlib.sha256(np.ascontiguousarray(obs).tobytes()).digest()]
    counts = np.zeros(2, dtype=np.int64)
    for noise in _noise():
        actions = _actions(config, obs, noise)
        obs, rewards, terminated, truncated, info = envs.step(actions)
        done = np.flatnonzero(terminated | truncated)
        final = [np.asarray(info["final_obs"][i], dtype=np.float32) for i in done]
        step = hashlib.sha256()
        for array in (obs, rewards, terminated, truncated, done, *final):
            step.update(np.ascontiguousarray(array).tobytes())
        digests.append(step.digest())
        counts += (int(terminated.sum()), int(truncated.sum()))
    table = np.frombuffer(b"".join(digests), dtype=np.uint8).reshape(len(digests), 32)
    return table, counts


@pytest.mark.parametrize("config", CONFIGS)
def test_study_env_rollout_matches_the_recording(config: str) -> None:
    recorded = np.load(FIXTURE)
    digests, counts = rollout_digests(config)
    np.testing.assert_array_equal(counts, recorded[f"{config}_counts"])
    differ = np.flatnonzero((digests != recorded[f"{config}_digests"]).any(axis=1))
    assert differ.size == 0, f"{config}: first differing step {differ[0]} (0: the reset)"


def test_the_recording_exercises_every_ending() -> None:
    recorded = np.load(FIXTURE)
    terminations, truncations = recorded["design_counts"]
    assert terminations > NUM_ENVS
    assert truncations > NUM_ENVS // 4
    assert recorded["literal_counts"][1] == NUM_ENVS  # never terminates: every sub-env truncates


if __name__ == "__main__":
    arrays: dict[str, NDArray[np.generic]] = {}
    for name in CONFIGS:
        arrays[f"{name}_digests"], arrays[f"{name}_counts"] = rollout_digests(name)
        print(name, "terminations, truncations:", arrays[f"{name}_counts"])
    np.savez_compressed(FIXTURE, **arrays)  # type: ignore[arg-type]
