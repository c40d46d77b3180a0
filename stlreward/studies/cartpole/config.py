"""The cart-pole study's task (spec (5) and its signals) and settings (:class:`CartPoleConfig`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from stlreward.experiments import arms
from stlreward.experiments.arms import Shaping
from stlreward.experiments.config import ConfigError, EvaluationSchedule, RunAxes, embedded
from stlreward.learners.dqn import DQNSettings

ENV_ID = "CartPole-v1"
DT = 0.02  # CartPole-v1's integration step tau, in seconds
SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"
SIGNALS = {"x": 0, "x_dot": 1, "theta": 2, "theta_dot": 3}
STL_WINDOW = 1000
"""Env steps per row of each run's ``stl.csv`` (two episodes or more of up to 500 steps)."""
ARMS = arms.ARMS


DQN_KEYS = (
    *("gamma", "learning_rate", "buffer_size", "target_update", "target_update_unit", "loss"),
    *("net_arch", "batch_size", "learning_starts", "train_freq", "exploration_fraction"),
    "exploration_final_eps",
)
"""The DQN settings a config file sets, as ``learner.<name>``; the others stay SB3's."""


def paper_dqn() -> DQNSettings:
    """Double DQN of Table I (γ 0.95, learning rate 1e-3, a replay memory of 2000, the target
    network synced every 15 episodes, squared-error loss, minibatch 64); the rest is SB3's
    default: ``train_freq`` 4 (1 learned worse, docs/results/table1-reading.md), a (64, 64)
    ReLU MLP."""
    # Table I does not say what its 15 counts; every 15 episodes kept Q-values in range and
    # learned best at 50k steps (table1-reading.md), and under SB3's Huber loss it diverges.
    return DQNSettings(
        n_actions=2,
        gamma=0.95,
        learning_rate=1e-3,
        buffer_size=2000,
        batch_size=64,
        target_update=15,
        target_update_unit="episodes",
        loss="mse",
    )


@dataclass(frozen=True)
class LearnerConfig:
    """The learner: the vectorised learner's own settings, and which implementation runs them."""

    dqn: DQNSettings = embedded(paper_dqn, DQN_KEYS)
    """Double DQN (:data:`DQN_KEYS` are this section's settings)"""
    implementation: Literal["vectorized", "sb3"] = "vectorized"
    """'vectorized': all seeds of an arm in one process (stlreward.learners); 'sb3': one
    Stable-Baselines3 process per run; the same algorithm (results/vectorized-equivalence.md)"""

    def __post_init__(self) -> None:
        if self.implementation not in ("vectorized", "sb3"):
            raise ConfigError(
                f"learner.implementation must be 'vectorized' or 'sb3', received "
                f"{self.implementation!r}"
            )


def paper_shaping() -> Shaping:
    """The paper's shaping of cart-pole: spec (5) under the filtering semantics (+, ×, 1, 0),
    τ_p = w = 15 steps (Table I), a terminating step worth ⊥ (0 under filtering)."""
    return Shaping(
        spec=SPEC, semantics="filtering", partial_length=15, past_window=15, terminal_reward="worst"
    )


@dataclass(frozen=True)
class EvaluationConfig(EvaluationSchedule):
    """Deterministic evaluation on fixed, held-out episodes."""

    solved_length: float = 475.0
    """an evaluation with at least this mean episode length counts as solving"""


@dataclass(frozen=True)
class CartPoleConfig(RunAxes):
    """The whole experiment: arms × seeds, each a run of ``steps`` env steps."""

    arms: tuple[str, ...] = ARMS
    steps: int = 50_000
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    shaping: Shaping = field(default_factory=paper_shaping)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)

    def __post_init__(self) -> None:
        arms.check_runs(self, DT, SIGNALS)
