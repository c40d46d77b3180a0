"""The quadrotor case study: its config, its evaluation metrics by hand, a tiny run end to end."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import stlreward as sr
from stlreward.cli.main import main
from stlreward.envs import QuadrotorVectorEnv
from stlreward.envs.quadrotor_v0 import DT, worst_step_reward
from stlreward.envs.wrappers.vector import TerminalReward
from stlreward.experiments import arms
from stlreward.experiments.config import ConfigError, from_mapping, load_config
from stlreward.experiments.logs import steps_to_solve, summary
from stlreward.experiments.records import NoRunsError
from stlreward.experiments.report import TrainingCurve, _training_curves
from stlreward.learners.ppo import PPOAgent, PPOTrainer
from stlreward.studies import quadrotor
from stlreward.studies.quadrotor import (
    EnvConfig,
    EvaluationConfig,
    LearnerConfig,
    QuadrotorConfig,
)

HOVER = 0.3446  # the motor command of hover speed, 1760 rad/s (docs/envs/quadrotor.md)
CONFIGS = Path(__file__).parents[2] / "examples" / "configs"
RESULTS = Path(__file__).parents[2] / "docs" / "results"


class ConstantController:
    """A stand-in for a trained model: the same four motor commands whatever it sees."""

    def __init__(self, command: float) -> None:
        self.command = command

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        assert deterministic
        return np.full((len(obs), 4), self.command, dtype=np.float32), None


def hand_metrics(command: float, seed: int) -> dict[str, float]:
    """One episode on the single env with a Python loop, the metrics computed step by step."""
    env = gym.make("stlreward/Quadrotor-v0")
    obs, _ = env.reset(seed=seed)
    states, total, done = [], 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(np.full(4, command, dtype=np.float32))
        states.append(obs.astype(np.float64))
        total += float(reward)
        done = terminated or truncated
    first_reach, violations, crashed = None, 0, False
    for k, s in enumerate(states):
        distance = math.dist(s[0:3], s[12:15])
        if first_reach is None and distance <= 0.05 and (k + 1) * 0.005 <= 5.0:
            first_reach = k
        violations += math.hypot(*s[9:12]) > math.radians(5)
        crashed = crashed or s[15] == 1.0
    s = np.array(states)
    rho = sr.robustness(
        quadrotor.SPEC, {"pos": s[:, 0:3], "goal": s[:, 12:15], "omega": s[:, 9:12]}, dt=0.005
    )
    return {
        "success": float(first_reach is not None),
        "time_to_goal": math.nan if first_reach is None else (first_reach + 1) * 0.005,
        "final_distance": math.dist(s[-1, 0:3], s[-1, 12:15]),
        "rate_violation": violations / len(states),
        "crash": float(crashed),
        "satisfied": float(rho[0] > 0),
        "env_return": total,
        "length": len(states),
    }


@pytest.mark.parametrize("command", [HOVER, -1.0])
def test_evaluation_metrics_match_a_hand_computation(command: float) -> None:
    evaluation = EvaluationConfig(episodes=3, seed=7)
    episodes = quadrotor.rollout(ConstantController(command), evaluation, EnvConfig())
    metrics = quadrotor.episode_metrics(episodes)
    assert episodes.states.shape == (3, 1001, 16)
    for i in range(3):
        expected = hand_metrics(command, 7 + i)
        assert episodes.lengths[i] == expected.pop("length") == 1000
        for key, value in expected.items():
            np.testing.assert_allclose(metrics[key][i], value, rtol=1e-6, err_msg=key)
    if command == -1.0:  # motors off: every quadrotor falls from about 1 m and lies there
        np.testing.assert_array_equal(metrics["crash"], 1.0)
        np.testing.assert_array_equal(metrics["success"], 0.0)
        assert (metrics["final_distance"] >= 0.5).all()  # goals are at least 0.5 m up


@pytest.mark.parametrize(
    ("section", "key", "inert", "other"),
    [
        ("env", "curriculum_steps", 0, 1000),
        ("env", "curriculum_start", 0.1, 0.5),
        ("env", "near_goal_share", 0.0, 0.3),
        ("env", "near_goal_scale", 0.05, 0.1),
        ("learner", "use_sde", False, True),
        ("learner", "sde_sample_freq", 0, 4),
        ("learner", "error_integral_scale", "clip", "running"),
    ],
)
def test_a_deleted_setting_loads_at_its_inert_value_only(
    section: str, key: str, inert: object, other: object
) -> None:
    """The published resolved configs hold deleted settings at the values that did nothing."""
    loaded = from_mapping(QuadrotorConfig, {section: {key: inert}})
    assert loaded == QuadrotorConfig()
    with pytest.raises(ConfigError, match=rf"{key} was removed \(it .+\); only its inert value"):
        from_mapping(QuadrotorConfig, {section: {key: other}})


def test_evaluation_with_crash_termination_masks_ended_episodes() -> None:
    evaluation = EvaluationConfig(episodes=2, seed=3)
    env = EnvConfig(terminate_on_collision=True)
    episodes = quadrotor.rollout(ConstantController(-1.0), evaluation, env)
    assert (episodes.lengths < 1000).all()  # each episode ended at its crash
    for i, length in enumerate(episodes.lengths):
        assert episodes.states[i, length, 15] == 1.0  # the crash is the last sample
        assert np.isnan(episodes.states[i, length + 1 :]).all()
        assert np.isnan(episodes.rewards[i, length:]).all()
    np.testing.assert_array_equal(quadrotor.episode_metrics(episodes)["crash"], 1.0)


def test_config_defaults_are_table_ii() -> None:
    learner = LearnerConfig()
    assert (learner.ppo.gamma, learner.ppo.learning_rate) == (0.95, 1e-3)
    assert (learner.ppo.vf_coef, learner.ppo.ent_coef, learner.ppo.max_grad_norm) == (
        0.5,
        0.01,
        0.5,
    )
    assert (learner.ppo.n_envs, learner.ppo.n_steps, learner.ppo.batch_size) == (4, 100, 32)
    assert learner.ppo.clip_range == 0.2
    config = QuadrotorConfig()
    assert config.shaping.partial_length == 100
    assert config.shaping.semantics == "classical"
    assert sr.parse(config.shaping.spec) == sr.parse(
        "always(eventually[0:5](norm(pos - goal) <= 0.05) and norm(omega) <= 5 deg/s)"
    )
    assert config.env.terminate_on_collision is False
    assert config.shaping.terminal_reward == pytest.approx(-60.5 / (1 - learner.ppo.gamma))
    assert config.evaluation.episodes >= 20


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"arms": ["vanilla", "bnhr"]}, "unknown arm 'bnhr'"),
        ({"steps": 0}, "must be positive"),
        ({"evaluation": {"trajectories": 30}}, r"trajectories must be in 0 … episodes \(20\)"),
        ({"learner": {"n_epoch": 4}}, "unknown key 'n_epoch'"),
        ({"learner": {"policy_inputs": "relative"}}, "needs env.extended_observation"),
        (
            {"learner": {"policy_inputs": "relativ"}},
            r"must be one of \('all', 'relative', 'heading'\)",
        ),
        (
            {"env": {"extended_observation": True}, "learner": {"policy_inputs": "heading"}},
            "'heading' needs env.heading_frame",
        ),
        ({"env": {"heading_frame": True}}, "heading_frame needs env.extended_observation"),
        (
            {"learner": {"policy_inputs": "relative", "implementation": "sb3"}},
            "needs the vectorized learner",
        ),
        ({"evaluation": {"select_over": 1.0}}, r"select_over must be in \[0, 1\)"),
        ({"evaluation": {"select_over": 0.5, "every": 0}}, "needs evaluation.every > 0"),
        (
            {"evaluation": {"select_over": 0.5, "validation_seed": 1_000_010}},
            r"seeds 1000010 … 1000049\) overlap the held-out ones \(1000000 … 1000019\)",
        ),
        (
            {"evaluation": {"select_over": 0.5}, "learner": {"implementation": "sb3"}},
            "select_over is implemented by the vectorized learner only",
        ),
        (
            {"evaluation": {"select_over": 0.5, "validation_episodes": 0}},
            "validation_episodes must be >= 1",
        ),
    ],
)
def test_bad_config_is_a_clear_error(data: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        from_mapping(QuadrotorConfig, data)


@pytest.mark.parametrize(
    "path",
    [CONFIGS / "quadrotor_design.toml", RESULTS / "quadrotor-config.json"],
    ids=["toml", "results-json"],
)
def test_the_design_config_file_is_the_learning_design(path: Path) -> None:
    """``quadrotor_design.toml`` writes out LEARNING_DESIGN (with its budget and model selection,
    which are not part of the design), and the results page's resolved config is its run.
    That run drew its sub-envs' seeds as SB3 does (``env_seeding = "offset"``), which is how
    runs are seeded, not part of the design; new runs of the design have streams of their own.
    """
    written = load_config(QuadrotorConfig, path)
    design = quadrotor.learning_design()
    assert (written.learner.ppo.env_seeding, design.learner.ppo.env_seeding) == (
        "offset",
        "independent",
    )
    written = from_mapping(
        QuadrotorConfig, {"learner": {"env_seeding": "independent"}}, base=written
    )
    for section in ("env", "learner", "shaping"):
        assert getattr(written, section) == getattr(design, section)


def test_a_relative_policy_ignores_the_absolute_position_and_goal() -> None:
    config = from_mapping(
        QuadrotorConfig,
        {"env": {"extended_observation": True}, "learner": {"policy_inputs": "relative"}},
    )
    ignored = config.learner.ppo_settings().policy_ignores
    # the ignored columns are the position and the goal, and only those ...
    assert ignored == (0, 1, 2, 12, 13, 14)
    # ... whose difference the policy still sees
    env = quadrotor.vector_env(3, config.env, config.learner.ppo.gamma)
    obs, _ = env.reset(seed=0)
    position, goal = obs[:, list(ignored[:3])], obs[:, list(ignored[3:])]
    np.testing.assert_allclose(obs[:, 16:19], goal - position, atol=1e-6)
    assert LearnerConfig().ppo_settings().policy_ignores == ()


def test_a_heading_policy_reads_its_velocity_in_the_heading_frame_only() -> None:
    config = from_mapping(
        QuadrotorConfig,
        {
            "env": {"extended_observation": True, "heading_frame": True},
            "learner": {"policy_inputs": "heading"},
        },
    )
    ignored = config.learner.ppo_settings().policy_ignores
    assert sorted(ignored) == [0, 1, 2, 6, 7, 8, 12, 13, 14]
    env = quadrotor.vector_env(3, config.env, config.learner.ppo.gamma)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 26)
    # what it reads instead: the same speed and height change, turned by the yaw
    np.testing.assert_allclose(
        np.linalg.norm(obs[:, 23:26], axis=1), np.linalg.norm(obs[:, 6:9], axis=1), rtol=1e-5
    )
    np.testing.assert_allclose(obs[:, 25], obs[:, 8], atol=1e-6)
    assert not np.allclose(obs[:, 23:25], obs[:, 6:8], atol=1e-4)  # the start yaws are not 0


def test_the_error_integral_scaled_by_its_clip_is_the_observations_last_three_values() -> None:
    data: dict[str, dict[str, object]] = {
        "env": {"extended_observation": True, "error_integral": 0.1}
    }
    assert from_mapping(QuadrotorConfig, data).fixed_scales() == ()  # nothing is normalised
    data["learner"] = {"normalize_observations": True}
    config = from_mapping(QuadrotorConfig, data)
    assert config == from_mapping(
        QuadrotorConfig, {**data, "learner": {**data["learner"], "error_integral_scale": "clip"}}
    )
    with pytest.raises(ConfigError, match="by their running statistics at 'running'"):
        from_mapping(
            QuadrotorConfig,
            {**data, "learner": {**data["learner"], "error_integral_scale": "running"}},
        )
    fixed = config.fixed_scales()
    assert fixed == ((23, 0.1), (24, 0.1), (25, 0.1))
    assert config.learner.ppo_settings(fixed).fixed_scales == fixed
    assert config.ppo_settings().fixed_scales == fixed  # what training uses
    # those columns are the integral's (the env appends it last): 0 at a reset, far from goals
    env = quadrotor.vector_env(2, config.env, config.learner.ppo.gamma)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, 26)
    np.testing.assert_array_equal(obs[:, 23:26], 0.0)


def test_summary_and_steps_to_solve() -> None:
    means = summary(
        {"a": np.array([1.0, 3.0]), "t": np.array([np.nan, 2.0]), "n": np.array([np.nan])}
    )
    assert means["a"] == 2.0 and means["t"] == 2.0 and math.isnan(means["n"])  # noqa: PT018
    rows = [{"step": s, "success": v} for s, v in [(1, 1.0), (2, 0.5), (3, 0.9), (4, 0.95)]]
    assert steps_to_solve(rows, "success", 0.9, 2) == 3
    assert steps_to_solve(rows, "success", 0.9, 3) is None


def test_normalised_training_curve_spans_zero_to_one(tmp_path: Path) -> None:
    runs = []
    for seed, scale in enumerate((1.0, 3.0)):
        folder = tmp_path / f"bhnr__seed{seed}"
        folder.mkdir()
        rows = [[step, -scale * 100 / step] for step in (100, 200, 300, 400)]
        with open(folder / "rollouts.csv", "w", newline="") as handle:
            csv.writer(handle).writerows([["step", "reward"], *rows])
        runs.append((folder, {}))
    grid = np.array([100.0, 200.0, 300.0, 400.0])
    curve = TrainingCurve("reward", "reward", log="rollouts.csv", normalise=True)
    curves = _training_curves(runs, grid, 1, curve)
    assert curves.min() == 0.0 and curves.max() == 1.0  # noqa: PT018
    raw = _training_curves(runs, grid, 1, TrainingCurve("reward", "reward", log="rollouts.csv"))
    np.testing.assert_allclose(curves, (raw - raw.min()) / (raw.max() - raw.min()))


def test_tiny_experiment_writes_runs_figures_and_report(tmp_path: Path) -> None:
    config = QuadrotorConfig(
        seeds=1,
        steps=800,
        workers=1,
        evaluation=EvaluationConfig(episodes=2, every=400, trajectories=2),
    )
    config = from_mapping(QuadrotorConfig, {"learner": {"n_epochs": 2}}, base=config)
    report = quadrotor.CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    text = report.read_text()
    assert "| vanilla | 1 |" in text and "| bhnr | 1 |" in text  # noqa: PT018
    for name in ("quadrotor.png", "quadrotor_trajectories.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"
    scales = {}
    for arm in ("vanilla", "bhnr"):
        run = tmp_path / f"{arm}__seed0"
        result = json.loads((run / "result.json").read_text())["result"]
        assert len(result["eval_success"]) == 2
        assert result["train_steps_per_s"] > 0
        with open(run / "eval.csv") as handle:
            assert [int(float(r["step"])) for r in csv.DictReader(handle)] == [400, 800]
        with open(run / "rollouts.csv") as handle:
            rollouts = list(csv.DictReader(handle))
        assert [int(r["step"]) for r in rollouts] == [400, 800]
        scales[arm] = float(rollouts[-1]["reward"]) / float(rollouts[-1]["env_reward"])
        with open(run / "stl.csv") as handle:  # no episode ends in 800 steps of Table II's env
            windows = list(csv.DictReader(handle))
        assert [(float(w["step"]), float(w["rewards"])) for w in windows] == [
            (400, 400),
            (800, 400),
        ]
        assert all(w.get("episodes", "") == "" for w in windows)
        with np.load(run / "trajectories.npz") as data:
            assert data["positions"].shape == (2, 1001, 3)
            assert data["goals"].shape == (2, 3)
        # the saved policy flies the final evaluation again, to the same place
        again = quadrotor.episode_metrics(
            quadrotor.rollout(
                PPOAgent.load(run / "policy.pt"),
                config.evaluation,
                config.env,
                config.learner.ppo.gamma,
            )
        )
        np.testing.assert_allclose(
            again["final_distance"], result["eval_final_distance"], rtol=1e-5
        )
        assert list((run / "tb").glob("run_*/events.out.tfevents.*"))
    # vanilla learns from reward (6) itself; bhnr from robustness values hundreds of times larger
    assert scales["vanilla"] == pytest.approx(1.0, rel=1e-5)
    assert scales["bhnr"] > 10
    # a second start finds every run finished and only redraws the report
    assert quadrotor.CASE_STUDY.run_experiment(config, tmp_path, quiet=True) == report


def test_the_sb3_implementation_writes_the_same_run_files(tmp_path: Path) -> None:
    """The vectorised learner is the default; ``learner.implementation = "sb3"`` trains the
    same algorithm with Stable-Baselines3, run by run, into the same files."""
    assert LearnerConfig().implementation == "vectorized"
    learner = from_mapping(LearnerConfig, {"n_epochs": 1, "implementation": "sb3"})
    config = QuadrotorConfig(
        arms=("bhnr",),
        seeds=1,
        steps=400,
        workers=1,
        learner=learner,
        evaluation=EvaluationConfig(episodes=2, every=0, trajectories=1),
    )
    quadrotor.CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    run = tmp_path / "bhnr__seed0"
    assert sorted(p.name for p in run.iterdir()) == sorted(
        [
            "episodes.csv",
            "eval.csv",
            "model.zip",
            "result.json",
            "rollouts.csv",
            "status.json",
            "stl.csv",
            "tb",
            "trajectories.npz",
        ]
    )
    with pytest.raises(
        ConfigError,
        match="normalize_observations and normalize_rewards are implemented by the vectorized",
    ):
        from_mapping(LearnerConfig, {"implementation": "sb3", "normalize_observations": True})


@pytest.mark.parametrize("arm", ["vanilla", "bhnr_scaled"])
def test_stl_log_counts_every_step_and_episode_of_each_rollout(tmp_path: Path, arm: str) -> None:
    """stl.csv, checked against episodes.csv: a window per rollout with every delivered reward
    and every episode that ended in it, judged by spec (7) (scaled for ``bhnr_scaled``)."""
    design = json.loads(json.dumps(quadrotor.LEARNING_DESIGN))
    design["env"]["max_speed"] = 0.3  # untrained policies end episodes within the run
    design["learner"].update(n_envs=4, n_steps=64, batch_size=128, n_epochs=1)
    config = from_mapping(
        QuadrotorConfig,
        {
            **design,
            "arms": [arm],
            "seeds": 2,
            "steps": 512,
            "workers": 1,
            "evaluation": {"episodes": 1, "every": 0, "trajectories": 1},
        },
    )
    quadrotor.CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    for seed in (0, 1):
        run = tmp_path / f"{arm}__seed{seed}"
        with open(run / "stl.csv") as handle:
            windows = list(csv.DictReader(handle))
        with open(run / "episodes.csv") as handle:
            ends = [int(row["step"]) for row in csv.DictReader(handle)]
        assert [float(w["step"]) for w in windows] == [256.0 * k for k in (1, 2)]
        assert ends
        assert all(float(w["rewards"]) == 256 for w in windows)
        before = 0
        for window in windows:
            step = float(window["step"])
            ended = sum(before < end <= step for end in ends)
            assert float(window.get("episodes") or 0) == ended
            before = step
            if ended:
                shares = {k: float(v) for k, v in window.items() if k.startswith("binding/")}
                assert len(shares) == 2
                assert sum(shares.values()) == pytest.approx(1.0)
                if arm == "bhnr_scaled":
                    assert any("/ 0.05" in key for key in shares)
    report = (tmp_path / "report.md").read_text()
    assert "## What the spec said during training" in report
    assert f"| {arm} | 2 | binds: `eventually[0:5](norm(pos - goal)" in report


def test_the_scaled_arm_divides_each_predicate_by_its_scale() -> None:
    config = from_mapping(
        QuadrotorConfig,
        {"arms": ["bhnr_scaled"], "shaping": {"scales": {"pos": 0.05, "omega": 0.1}}},
    )
    shaper = arms.make_shaper("bhnr_scaled", config.shaping, DT)
    assert isinstance(shaper, sr.BHNR) and shaper.scales == {"pos": 0.05, "omega": 0.1}  # noqa: PT018
    rng = np.random.default_rng(0)
    signals = {
        "pos": rng.normal(size=(100, 3)),
        "goal": np.zeros((100, 3)),
        "omega": rng.normal(size=(100, 3)),
    }
    # by hand: the spec in those units, (0.05 − ‖x − g‖) / 0.05 = 1 − ‖x/0.05 − g/0.05‖, ...
    by_hand = sr.BHNR(
        "G(F[0,5](norm(pos - goal) <= 1) & norm(omega) <= 0.872664626)", "classical", DT
    )
    units = {
        "pos": signals["pos"] / 0.05,
        "goal": signals["goal"] / 0.05,
        "omega": signals["omega"] / 0.1,
    }
    np.testing.assert_allclose(shaper.rewards(signals), by_hand.rewards(units), rtol=1e-6)
    # a numeric terminal reward bounds the unscaled rewards' worst return; over the smallest
    # scale it bounds the scaled ones
    assert shaper.resolve_terminal_reward() == pytest.approx(config.shaping.terminal_reward / 0.05)
    plain = arms.make_shaper("bhnr", config.shaping, DT)
    assert not np.allclose(plain.rewards(signals), by_hand.rewards(units))
    for scales in ({}, {"pos": 0.0}):
        with pytest.raises(ConfigError, match="bhnr_scaled' needs shaping.scales"):
            from_mapping(QuadrotorConfig, {"arms": ["bhnr_scaled"], "shaping": {"scales": scales}})
    with pytest.raises(ConfigError, match="shaping: scales.pos must be float"):
        from_mapping(QuadrotorConfig, {"shaping": {"scales": {"pos": "big"}}})


def test_cli_runs_the_quadrotor_case(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "tiny.toml"
    config.write_text("[learner]\nn_epochs = 1\n[evaluation]\nepisodes = 1\ntrajectories = 1\n")
    out = tmp_path / "out"
    argv = ["experiment", "quadrotor", "--config", str(config), "--seeds", "1", "--steps", "400"]
    assert (
        main([*argv, "--workers", "1", "--arms", "bhnr", "--eval-every", "0", "--out", str(out)])
        == 0
    )
    assert "| bhnr | 1 |" in capsys.readouterr().out
    saved = json.loads((out / "config.json").read_text())
    assert saved["steps"] == 400 and saved["learner"]["n_epochs"] == 1  # noqa: PT018
    assert main([*argv, "--arms", "nope", "--out", str(out)]) == 2


def test_learning_design_is_valid_and_keeps_table_ii_as_the_default() -> None:
    design = quadrotor.learning_design()
    assert design.env.terminate_on_collision and design.env.action_scale == 0.15  # noqa: PT018
    assert design.shaping.terminal_reward == pytest.approx(-60.5 / (1 - design.learner.ppo.gamma))
    terminal = _terminal_reward(quadrotor.vector_env(1, design.env, design.learner.ppo.gamma))
    # ending an episode never pays: no step inside the region is as bad as the terminal reward
    assert terminal == pytest.approx(worst_step_reward(2.5, 5.0) / (1 - design.learner.ppo.gamma))
    assert terminal < -1.0
    # Table II: the paper's env itself, no termination
    assert isinstance(quadrotor.vector_env(1, QuadrotorConfig().env, 0.95), QuadrotorVectorEnv)


def _terminal_reward(env: object) -> float | None:
    while not isinstance(env, TerminalReward):
        if not hasattr(env, "env"):
            return None
        env = env.env
    return env.terminal_reward


def test_reference_controller_flies_the_evaluation_episodes() -> None:
    for config in (QuadrotorConfig(), quadrotor.learning_design()):
        result = quadrotor.reference_result(config)
        assert result["success"] == result["hold"] == 1.0
        assert result["crash"] == 0.0 and result["final_distance"] < 0.01  # noqa: PT018
        # it reaches every goal, yet spec (7) fails: its rates exceed 5°/s on the way
        assert result["satisfied"] == 0.0 and result["rho_rate"] < 0 < result["rho_reach"]  # noqa: PT018


@pytest.mark.expensive
def test_a_short_run_on_the_learning_design_flies_longer_than_the_untrained_policy(
    tmp_path: Path,
) -> None:
    """4M env steps of two vanilla seeds in one batch on the design, its learning rate annealed
    over the 4M (about 10 minutes on one core): on the 20 held-out episodes each policy stays
    in the air and inside the region longer than the untrained one, the two end on average at
    less than a tenth of the untrained policy's distance from its goal (its mean action is
    about 0: open-loop hover, which drifts out of the region in 2.2 s, 2.5 m away), and one
    reaches some goals. Two seeds, because about one seed in ten arrives late on every annealed
    design: on design v15, annealed over 8M, seeds 76 and 78 were still 0.37 and 0.69 m from
    their goals at 3M (docs/results/quadrotor.md)."""
    design = quadrotor.learning_design()
    config = dataclasses.replace(
        design,
        arms=("vanilla",),
        seeds=2,
        workers=1,
        steps=4_000_000,
        evaluation=EvaluationConfig(episodes=20, every=0),
    )

    class Hover:
        def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
            return np.zeros((len(obs), 4), dtype=np.float32), None

    untrained = quadrotor.evaluate(Hover(), design.evaluation, design.env, design.learner.ppo.gamma)
    quadrotor.CASE_STUDY.run_experiment(config, tmp_path, quiet=True)
    results = [
        json.loads((tmp_path / f"vanilla__seed{seed}" / "result.json").read_text())["result"]
        for seed in (0, 1)
    ]
    for result in results:
        assert result["flight_time"] > 1.5 * untrained["flight_time"].mean()
    distance = np.mean([result["final_distance"] for result in results])
    assert distance < 0.1 * untrained["final_distance"].mean()
    assert max(result["success"] for result in results) > 0


def _tiny_design(**evaluation: object) -> QuadrotorConfig:
    design = json.loads(json.dumps(quadrotor.LEARNING_DESIGN))
    design["learner"].update(n_envs=4, n_steps=64, batch_size=128, n_epochs=1)
    return from_mapping(
        QuadrotorConfig,
        {
            **design,
            "arms": ["vanilla"],
            "seeds": 3,
            "steps": 1280,
            "workers": 1,
            "evaluation": {"episodes": 3, "every": 256, "trajectories": 1, **evaluation},
        },
    )


def test_selection_keeps_the_validation_best_policy_and_reports_the_last(tmp_path: Path) -> None:
    """With ``select_over``, each run's result is the policy of the last half of its steps
    that scored best on the validation episodes, flown on the held-out ones; training and the
    learning curves are those of a run without selection, and the last policy is reported."""
    plain, selecting = _tiny_design(), _tiny_design(select_over=0.5, validation_episodes=4)
    quadrotor.CASE_STUDY.run_experiment(plain, tmp_path / "plain", quiet=True)
    report = quadrotor.CASE_STUDY.run_experiment(selecting, tmp_path / "selecting", quiet=True)
    assert "validation episodes (seeds 2000000 …" in report.read_text()
    chose_earlier = 0
    for seed in range(3):
        a, b = (
            tmp_path / "plain" / f"vanilla__seed{seed}",
            tmp_path / "selecting" / f"vanilla__seed{seed}",
        )
        for name in ("eval.csv", "rollouts.csv", "episodes.csv"):
            assert (a / name).read_text() == (b / name).read_text(), name
        last = json.loads((a / "result.json").read_text())["result"]
        result = json.loads((b / "result.json").read_text())["result"]
        with open(b / "validation.csv") as handle:
            rows = list(csv.DictReader(handle))
        steps = [int(float(r["step"])) for r in rows]
        assert steps == [768, 1024, 1280]  # the evaluations of the last half, the final one too
        scores = [
            (float(r["hold"]), float(r["success"]), -float(r["final_distance"])) for r in rows
        ]
        best = max(range(len(rows)), key=lambda i: (scores[i], i))  # a tie: the later
        assert result["selected_step"] == steps[best]
        kept = [float(r["kept"]) for r in rows]
        assert kept == [float(scores[i] >= max(scores[: i + 1])) for i in range(len(rows))]
        for key in ("success", "hold", "final_distance"):
            assert result[f"last_{key}"] == pytest.approx(last[key])
        flown = quadrotor.evaluate(
            PPOAgent.load(b / "policy.pt"), selecting.evaluation, selecting.env, 0.995
        )
        np.testing.assert_allclose(
            flown["final_distance"], result["eval_final_distance"], rtol=1e-5
        )
        if steps[best] != 1280:
            chose_earlier += 1
            flown = quadrotor.evaluate(
                PPOAgent.load(b / "last_policy.pt"), selecting.evaluation, selecting.env, 0.995
            )
            np.testing.assert_allclose(
                flown["final_distance"], last["eval_final_distance"], rtol=1e-5
            )
        else:  # the last policy: the result is a plain run's, plus what selection adds
            timing = {"train_steps_per_s"}
            assert {k: v for k, v in last.items() if k not in timing} == {
                k: result[k] for k in last if k not in timing
            }
    assert chose_earlier  # the case this test is for: a policy before the last one


@pytest.mark.parametrize("saved_before_a_setting_was_retired", [False, True])
def test_an_interrupted_batch_continues_from_its_checkpoint_with_the_same_results(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, saved_before_a_setting_was_retired: bool
) -> None:
    """Killed in its third update and started again, a batch resumes from the checkpoint of
    its second rollout: its logs and results are those of a batch that never stopped. So does
    a checkpoint whose runs still name a setting since retired, at the value that did nothing
    (``learner.use_sde = false``), as a finished run's record would."""
    design = json.loads(json.dumps(quadrotor.LEARNING_DESIGN))
    design["env"]["max_speed"] = 0.3  # episodes end within the run
    design["learner"].update(n_envs=4, n_steps=64, batch_size=128, n_epochs=1)
    config = from_mapping(
        QuadrotorConfig,
        {
            **design,
            "arms": ["bhnr"],
            "seeds": 2,
            "steps": 1024,
            "workers": 1,
            "evaluation": {
                "episodes": 2,
                "every": 512,
                "trajectories": 1,
                "select_over": 0.5,  # the policy kept so far is part of the checkpoint
                "validation_episodes": 2,
            },
        },
    )
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    quadrotor.CASE_STUDY.run_experiment(config, straight, quiet=True)

    # a checkpoint before each rollout
    monkeypatch.setattr(quadrotor.training, "CHECKPOINT_EVERY_S", 0.0)
    update, calls = PPOTrainer.update, []

    def killed_in_the_third(trainer: PPOTrainer, rollout: object) -> object:
        calls.append(trainer.num_timesteps)
        if len(calls) == 3 and not hasattr(trainer, "survived"):
            raise RuntimeError("killed")
        return update(trainer, rollout)  # type: ignore[arg-type]

    monkeypatch.setattr(PPOTrainer, "update", killed_in_the_third)
    with pytest.raises(NoRunsError):  # every run of the batch failed
        quadrotor.CASE_STUDY.run_experiment(config, resumed, quiet=True)
    run = resumed / "bhnr__seed1"
    assert (run / "failed.json").exists()
    assert not (run / "result.json").exists()
    assert (resumed / "bhnr__seed0" / "checkpoint.pkl").exists()
    if saved_before_a_setting_was_retired:
        _name_a_retired_setting_in_the_checkpoint(resumed, seeds=(0, 1))
    calls.clear()
    monkeypatch.setattr(PPOTrainer, "survived", True, raising=False)
    quadrotor.CASE_STUDY.run_experiment(config, resumed, quiet=True)
    assert calls == [768, 1024]  # the first two updates came from the checkpoint

    timing = {"train_steps_per_s"}
    for seed in (0, 1):
        a, b = straight / f"bhnr__seed{seed}", resumed / f"bhnr__seed{seed}"
        first, second = (json.loads((d / "result.json").read_text())["result"] for d in (a, b))
        assert {k: v for k, v in first.items() if k not in timing} == {
            k: v for k, v in second.items() if k not in timing
        }
        for name in ("episodes.csv", "eval.csv", "rollouts.csv", "stl.csv", "validation.csv"):
            assert (a / name).read_text() == (b / name).read_text(), name
        with np.load(a / "trajectories.npz") as x, np.load(b / "trajectories.npz") as y:
            assert all(np.array_equal(x[key], y[key], equal_nan=True) for key in x.files)
        assert not list(b.glob("checkpoint.*"))  # removed once the batch finished


def _name_a_retired_setting_in_the_checkpoint(root: Path, seeds: tuple[int, ...]) -> None:
    """Rewrite a batch's checkpoint as a version that still had ``learner.use_sde`` saved it."""
    import pickle

    def older(member: dict) -> dict:
        params = json.loads(json.dumps(member["params"]))
        params["learner"]["use_sde"] = False
        return {**member, "params": params}

    for seed in seeds:
        mark = root / f"bhnr__seed{seed}" / "checkpoint.json"
        mark.write_text(json.dumps(older(json.loads(mark.read_text()))))
    path = root / f"bhnr__seed{seeds[0]}" / "checkpoint.pkl"
    saved = pickle.loads(path.read_bytes())
    saved["members"] = [older(member) for member in saved["members"]]
    path.write_bytes(pickle.dumps(saved, protocol=5))
