"""The cart-pole study's report: its results table's columns and learning figures."""

from __future__ import annotations

from pathlib import Path

from stlreward.experiments import arms
from stlreward.experiments.efficiency import efficiency, efficiency_table, plot_share_solved
from stlreward.experiments.records import write_text_atomic
from stlreward.experiments.report import (
    ARM_COLOURS,
    Metric,
    load_runs,
    small_run_warning,
    spec_section,
    write_report,
)
from stlreward.studies.cartpole.config import CartPoleConfig

# ----------------------------------------------------------------------------------------------
# The experiment: runs, then the figure and the table


METRICS = (
    Metric("length", "eval. episode length"),
    Metric("satisfied", "spec (5) satisfied, %", scale=100.0),
    Metric("drift_x", "mean abs(x), last 100 steps", "{:.3f}"),
    Metric("drift_x_dot", "mean abs(x_dot), last 100 steps", "{:.3f}"),
    Metric("inside", "time in abs(θ)<2° and abs(x)<0.5, %", scale=100.0),
    Metric("steps_to_solve", "steps to solve", "{:.0f}"),
)
PANELS = (
    ("length", "evaluation episode length (20 fixed episodes)"),
    ("drift_x", "cart drift: mean |x| over the last 100 steps"),
)


def write_cartpole_report(root: Path, config: CartPoleConfig, command: str = "") -> Path:
    """Write the figures and ``report.md`` of the finished runs under ``root``."""
    order = arms.KNOWN_ARMS
    figure, table = write_report(
        root,
        METRICS,
        PANELS,
        config.steps,
        "CartPole-v1, Double DQN: vanilla reward (4) against STL-shaped rewards of spec (5)",
        "cartpole.png",
        order=order,
    )
    runs = load_runs(root, order)
    evaluation = config.evaluation
    effort = efficiency(runs, "length", evaluation.solved_length, evaluation.solved_consecutive)
    solved_figure = plot_share_solved(
        root / "cartpole-solved.png",
        effort,
        ARM_COLOURS,
        f"CartPole-v1: seeds solved ({evaluation.solved_consecutive} evaluations in a row "
        f">= {evaluation.solved_length:g})",
    )
    reference = "vanilla" if "vanilla" in runs else next(iter(runs))
    report = root / "report.md"
    write_text_atomic(
        report,
        "# Cart-pole: Double DQN, vanilla against STL-shaped rewards\n\n"
        + (f"Command: `{command}`\n\n" if command else "")
        + small_run_warning(runs)
        + f"Config: `{root / 'config.json'}` (learner: {config.learner.implementation}). Each "
        "cell: mean [95 % bootstrap percentile CI] over seeds of the final evaluation; "
        f"evaluation on {evaluation.episodes} fixed held-out episodes with the greedy policy. "
        f"Steps to solve: the first of {evaluation.solved_consecutive} consecutive evaluations "
        f"with mean length >= {evaluation.solved_length:g} (runs that solved / all).\n\n"
        + table
        + f"\n\n![learning curves]({figure.name})\n\n"
        "## Sample efficiency\n\n"
        f"Per seed, from the evaluations every {evaluation.every} steps: the first with mean "
        f"length >= {evaluation.solved_length:g} (first success), the first of "
        f"{evaluation.solved_consecutive} in a row (solved; medians over the runs that did); "
        "AUC is the area under the evaluation-length curve over the span of steps (its mean "
        "level), mean [95 % bootstrap CI]. Tests against the reference arm, two-sided: "
        "log-rank on steps to solve (runs that never solved censored at the budget) and "
        "Mann–Whitney U on the AUC.\n\n"
        + efficiency_table(effort, reference, "episode length")
        + f"\n\n![share of seeds solved]({solved_figure.name})\n"
        + spec_section(runs),
    )
    return report
