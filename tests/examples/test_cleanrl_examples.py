"""The two CleanRL-style examples run at a tiny budget, and the rewards they trained on are the
shapers' rewards of the same episodes, computed offline."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import stlreward as sr

# each test runs an example's training loop: the slow tier
pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

pytest.importorskip("torch")


def load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_dqn_with_the_wrapper_reward_trains_on_the_specs_robustness() -> None:
    example = load("cleanrl_dqn_stl_reward")
    out = example.main(
        ["--total-timesteps", "1200", "--learning-starts", "400", "--train-frequency", "4"]
    )
    assert len(out["episodes"]) >= 3
    for states, rewards in out["episodes"]:
        signals = {name: states[:, index] for name, index in example.SIGNALS.items()}
        np.testing.assert_allclose(rewards, sr.robustness(example.SPEC, signals), atol=1e-6)
    assert out["returns"]


def expected_bhnr(rollout: dict, shaper: sr.BHNR, env: int, partial_length: int) -> np.ndarray:
    """BHNR rewards of one env's rollout rows: slices of ``partial_length`` from each episode's
    start, cut at episode ends and at the rollout's end; a terminating step gets ⊥ = 0."""
    rows = np.flatnonzero(rollout["valid"][:, env])
    out = np.zeros(len(rollout["valid"]))
    current: list[int] = []

    def close() -> None:
        if current:
            states = rollout["reached"][current, env]
            signals = {"x": states[:, 0], "x_dot": states[:, 1], "theta": states[:, 2]}
            out[current] = shaper.rewards(signals)
            current.clear()

    for row in rows:
        current.append(row)
        ended = rollout["terminated"][row, env] or rollout["truncated"][row, env]
        if ended or len(current) == partial_length:
            close()
        if rollout["terminated"][row, env]:
            out[row] = 0.0
    close()
    return out


def test_ppo_with_bhnr_through_the_recorder_trains_on_the_shapers_rewards() -> None:
    example = load("cleanrl_ppo_bhnr")
    out = example.main(["--total-timesteps", "1024", "--num-steps", "64", "--update-epochs", "1"])
    assert len(out["rollouts"]) == 4
    ended = sum(int(r["terminated"].sum()) for r in out["rollouts"])
    assert ended >= 1
    for rollout in out["rollouts"]:
        for env in range(rollout["valid"].shape[1]):
            expected = expected_bhnr(rollout, out["shaper"], env, out["partial_length"])
            np.testing.assert_allclose(rollout["rewards"][:, env], expected, atol=1e-12)
