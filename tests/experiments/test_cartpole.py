"""The cart-pole case study end to end on a tiny budget, and its evaluation metrics by hand."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import stlreward as sr
from stlreward.experiments.config import from_mapping
from stlreward.studies import cartpole
from stlreward.studies.cartpole import CartPoleConfig, EvaluationConfig


class LinearController:
    """A stand-in for a trained model: push right when gains · obs > 0."""

    def __init__(self, gains: tuple[float, float, float, float]) -> None:
        self.gains = np.array(gains)

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        assert deterministic
        return (obs @ self.gains > 0).astype(int), None


def test_evaluation_metrics_match_a_direct_rollout() -> None:
    import gymnasium as gym

    gains = (0.0, 0.0, 1.0, 0.3)  # balances the pole, lets the cart drift
    evaluation = EvaluationConfig(episodes=3, seed=7)
    metrics = cartpole.evaluate(LinearController(gains), evaluation)
    for i in range(3):
        env = gym.make("CartPole-v1")
        obs, _ = env.reset(seed=7 + i)
        states, done = [], False
        while not done:
            obs, _, terminated, truncated, _ = env.step(int(np.dot(gains, obs) > 0))
            states.append(obs)
            done = terminated or truncated
        s = np.array(states, dtype=np.float64)
        rho = sr.robustness(
            cartpole.SPEC, {"x": s[:, 0], "x_dot": s[:, 1], "theta": s[:, 2]}, dt=0.02
        )
        assert metrics["length"][i] == len(s)
        assert metrics["satisfied"][i] == float(rho[0] > 0)
        assert metrics["drift_x"][i] == np.abs(s[-100:, 0]).mean()
        assert metrics["drift_x_dot"][i] == np.abs(s[-100:, 1]).mean()
        inside = (np.abs(s[:, 2]) < math.radians(2)) & (np.abs(s[:, 0]) < 0.5)
        assert metrics["inside"][i] == inside.mean()


@pytest.mark.parametrize("implementation", ["vectorized", "sb3"])
def test_tiny_experiment_writes_runs_figure_and_report(tmp_path: Path, implementation: str) -> None:
    config = CartPoleConfig(
        arms=("vanilla", "bhnr"),
        seeds=1,
        steps=300,
        workers=1,
        evaluation=EvaluationConfig(episodes=3, every=150),
    )
    learner = {"learning_starts": 50, "implementation": implementation}
    config = from_mapping(CartPoleConfig, {"learner": learner}, base=config)
    report = cartpole.CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    text = report.read_text()
    assert "| vanilla | 1 |" in text and "| bhnr | 1 |" in text  # noqa: PT018
    assert (tmp_path / "cartpole.png").read_bytes()[:4] == b"\x89PNG"
    for arm in ("vanilla", "bhnr"):
        run = tmp_path / f"{arm}__seed0"
        result = json.loads((run / "result.json").read_text())["result"]
        assert len(result["eval_lengths"]) == 3
        with open(run / "eval.csv") as handle:
            assert [int(float(r["step"])) for r in csv.DictReader(handle)] == [150, 300]
        with open(run / "episodes.csv") as handle:
            episodes = list(csv.DictReader(handle))
        assert episodes
        assert int(episodes[-1]["step"]) <= 300
        assert list((run / "tb").glob("run_*/events.out.tfevents.*"))
        # stl.csv: one window (the run is shorter than STL_WINDOW), cut at the last step; its
        # episodes are those of episodes.csv, judged by spec (5) whatever the arm
        with open(run / "stl.csv") as handle:
            (window,) = list(csv.DictReader(handle))
        assert float(window["step"]) == 300
        assert float(window["episodes"]) == len(episodes)
        assert 0 < float(window["rewards"]) <= 300
        assert float(window["reward_min"]) <= float(window["reward_mean"])
        assert float(window["reward_mean"]) <= float(window["reward_max"])
        shares = [float(v) for k, v in window.items() if k.startswith("binding/")]
        assert len(shares) == 3  # F(|x_dot| < 0.01), |theta| < 2 deg, |x| < 0.5
        assert all(0 <= share <= 1 for share in shares)
        assert sum(shares) == pytest.approx(1.0)  # min of three: one binds at every step
        # an untrained policy drops the pole in tens of steps: never satisfied
        assert float(window["satisfied"]) == 0.0
        if arm == "vanilla":  # the env's reward, +1 a step but -10 at the failure
            assert {float(window["reward_max"]), float(window["reward_min"])} == {1.0, -10.0}
    # a second start finds every run finished and only redraws the report
    assert cartpole.CASE_STUDY.run_experiment(config, tmp_path, quiet=True) == report


def test_batched_evaluation_equals_the_sb3_paths_evaluation_for_each_agent() -> None:
    from stlreward.envs.cartpole_agents import SeededCartPoles
    from stlreward.learners.dqn import DQNSettings, VectorDoubleDQN
    from stlreward.shaping import EnvReward

    agents = VectorDoubleDQN(SeededCartPoles([0, 1]), EnvReward(), None, DQNSettings(), [3, 4])
    evaluation = EvaluationConfig(episodes=4)

    class AgentModel:  # SB3's predict() interface over one agent of the batch
        def __init__(self, agent: int) -> None:
            self.agent = agent

        def predict(self, obs: np.ndarray, deterministic: bool) -> tuple[np.ndarray, None]:
            batch = np.repeat(obs[None], 2, axis=0)
            return agents.greedy(batch)[self.agent], None

    batched = cartpole.evaluate_agents(agents.greedy, 2, evaluation)
    for agent in range(2):
        single = cartpole.evaluate(AgentModel(agent), evaluation)
        for key, values in single.items():
            np.testing.assert_allclose(batched[agent][key], values, err_msg=key)


def test_arms_in_one_batch_train_exactly_as_in_batches_of_their_own(tmp_path: Path) -> None:
    """The vectorised learner trains every arm of a config side by side (each a block with
    its own reward); an agent's run does not depend on the others, so one batch of two arms
    gives each run the result and logs that a batch of its arm alone gives."""
    from stlreward.experiments.records import RunContext

    config = CartPoleConfig(
        arms=("vanilla", "bhnr"),
        seeds=2,
        steps=400,
        evaluation=EvaluationConfig(episodes=2, every=200),
    )
    config = from_mapping(CartPoleConfig, {"learner": {"learning_starts": 50}}, base=config)
    specs = cartpole.CASE_STUDY.run_specs(config)
    mixed = [specs[i] for i in (2, 0, 3, 1)]  # arms interleaved: results keep this order

    def contexts(folder: str, batch: list) -> list[RunContext]:
        out = []
        for spec in batch:
            (tmp_path / folder / spec.run_id).mkdir(parents=True)
            out.append(RunContext(spec, tmp_path / folder / spec.run_id))
        return out

    together = cartpole.train_vectorized(mixed, contexts("one", mixed))
    apart = {}
    for arm in ("vanilla", "bhnr"):
        batch = [spec for spec in specs if spec.arm == arm]
        for spec, result in zip(
            batch, cartpole.train_vectorized(batch, contexts(arm, batch)), strict=True
        ):
            apart[spec.run_id] = result
    assert together == [apart[spec.run_id] for spec in mixed]
    for spec in mixed:
        for log in ("episodes.csv", "stl.csv", "eval.csv"):
            alone = (tmp_path / spec.arm / spec.run_id / log).read_text()
            assert (tmp_path / "one" / spec.run_id / log).read_text() == alone
