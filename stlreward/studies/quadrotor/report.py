"""The quadrotor study's report: its results tables' columns, learning figures and 3-D paths."""

from __future__ import annotations

from pathlib import Path

from stlreward.experiments.records import write_text_atomic
from stlreward.experiments.report import (
    Metric,
    TrainingCurve,
    load_runs,
    plot_trajectories,
    results_table,
    spec_section,
    write_report,
)
from stlreward.studies.quadrotor.config import QuadrotorConfig
from stlreward.studies.quadrotor.evaluation import REFERENCE, reference_result
from stlreward.studies.quadrotor.task import ARMS, GOAL_RADIUS, GOAL_TIME

# ----------------------------------------------------------------------------------------------
# The experiment: runs, then the figures and the table


METRICS = (
    Metric("success", "success (5 cm within 5 s), %", scale=100.0),
    Metric("hold", "hold (5 cm over the last 1 s), %", scale=100.0),
    Metric("final_distance", "final distance, m", "{:.3f}"),
    Metric("time_to_goal", "time to goal, s (successes)", "{:.2f}"),
    Metric("rate_violation", "steps with ‖θ̇‖ > 5°/s, %", scale=100.0),
    Metric("crash", "crashed, %", scale=100.0),
    Metric("satisfied", "spec (7) satisfied, %", scale=100.0),
    Metric("env_return", "eval. return of reward (6)", "{:.2f}"),
    Metric("reward_per_step", "own reward per step (training)", "{:.4f}"),
    Metric("rho_reach", "ρ reach conjunct, m", "{:.3f}"),
    Metric("rho_rate", "ρ rate conjunct, rad/s", "{:.3f}"),
    Metric("steps_to_solve", "steps to solve", "{:.0f}"),
    Metric("steps_to_hold_50", "steps to 50 % hold", "{:.0f}"),
    Metric("steps_to_hold_90", "steps to 90 % hold", "{:.0f}"),
    Metric("train_steps_per_s", "training env steps/s", "{:.0f}"),
)
LAST_POLICY_METRICS = (
    Metric("selected_step", "env step of the chosen policy", "{:.0f}"),
    Metric("last_success", "last policy: success, %", scale=100.0),
    Metric("last_hold", "last policy: hold, %", scale=100.0),
    Metric("last_final_distance", "last policy: final distance, m", "{:.3f}"),
)
"""With ``evaluation.select_over``: which policy the validation chose, and the last one's
held-out metrics."""
PANELS = (
    ("success", "evaluation success rate (fixed goals)"),
    ("hold", "evaluation hold rate (5 cm over the last 1 s)"),
    ("crash", "evaluation crash rate"),
    ("final_distance", "evaluation final distance to goal [m]"),
)
TRAINING = TrainingCurve(
    "reward",
    "own reward, normalised per arm",
    log="rollouts.csv",
    unit="rollout",
    normalise=True,
)
"""The paper's Fig. 3 reading: each arm's own reward, mapped to [0, 1] over that arm's runs."""


def write_quadrotor_report(root: Path, config: QuadrotorConfig, command: str = "") -> Path:
    """Write the figures and ``report.md`` of the finished runs under ``root``.

    Writes ``quadrotor.png`` (learning curves) and ``quadrotor_trajectories.png`` (final
    evaluation paths of each arm's first seed), and runs the reference controller on the same
    episodes for the table's last row.
    """
    reference = reference_result(config, root / REFERENCE)
    figure, table = write_report(
        root,
        METRICS,
        PANELS,
        config.steps,
        "Quadrotor, PPO: vanilla reward (6) against STL-shaped rewards of spec (7)",
        "quadrotor.png",
        order=ARMS,
        training=TRAINING,
    )
    # The controller's row, formatted like the arms' (one "seed": it is deterministic).
    table += (
        "\n" + results_table({REFERENCE: [(root, {"result": reference})]}, METRICS).split("\n")[2]
    )
    runs = load_runs(root, ARMS)
    paths = plot_trajectories(
        root / "quadrotor_trajectories.png",
        {**runs, REFERENCE: [(root / REFERENCE, {})]},
        "Final evaluation paths (circle: start, star: goal)",
        episodes=config.evaluation.trajectories,
    )
    evaluation = config.evaluation
    selection = ""
    if evaluation.select_over > 0:
        selection = (
            "\n\nEach run's result is the policy that did best on "
            f"{evaluation.validation_episodes} validation episodes (seeds "
            f"{evaluation.validation_seed} …, none of them held out) among the evaluations of "
            f"the last {evaluation.select_over:.0%} of its steps (hold, then success, then "
            "final distance), flown on the held-out goals; the learning curves are the "
            "policies as trained. Which one, and the last policy's held-out metrics:\n\n"
            + results_table(runs, LAST_POLICY_METRICS)
        )
    report = root / "report.md"
    write_text_atomic(
        report,
        "# Quadrotor: PPO, vanilla reward (6) against STL-shaped rewards of spec (7)\n\n"
        + (f"Command: `{command}`\n\n" if command else "")
        + f"Config: `{root / 'config.json'}`. Each cell: mean [95 % CI] over seeds; evaluation "
        f"of the deterministic policy on {evaluation.episodes} fixed held-out goals (seeds "
        f"{evaluation.seed} …). Success: within {GOAL_RADIUS * 100:g} cm of the goal within "
        f"{GOAL_TIME:g} s; time to goal: over the successful episodes only (runs with one / "
        f"all). Steps to solve: the first of {evaluation.solved_consecutive} consecutive "
        f"evaluations with success >= {evaluation.solved_success:.0%}; steps to 50 % / 90 % "
        "hold likewise with hold. Own reward per step: the scale of the reward each arm was "
        f"trained on. Env: {config.env}; terminal reward of the STL arms: "
        f"{config.shaping.terminal_reward:g}. Last row: the {REFERENCE} "
        "(stlreward.envs.controllers.GeometricController) on the same episodes.\n\n"
        + table
        + selection
        + f"\n\n![learning curves]({figure.name})\n\n"
        "First panel: each arm's own training reward (mean per step over each rollout), "
        "mapped to [0, 1] by that arm's minimum and maximum over its runs (the paper's "
        "Remark: the two rewards differ in scale by orders of magnitude); compare shapes, "
        "not levels. The evaluation panels are arm-independent.\n\n"
        f"![trajectories]({paths.name})\n" + spec_section(runs),
    )
    return report
