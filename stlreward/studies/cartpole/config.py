"""The cart-pole study's task (spec (5) and its signals) and settings (:class:`CartPoleConfig`)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Literal

from stlreward.experiments import arms
from stlreward.experiments.arms import Shaping
from stlreward.experiments.config import ConfigError, EvaluationSchedule
from stlreward.learners.batched import LearnerError
from stlreward.learners.dqn import DQNSettings

ENV_ID = "CartPole-v1"
DT = 0.02  # CartPole-v1's integration step tau, in seconds
SPEC = "G(F(abs(x_dot) < 0.01) & abs(theta) < 2 deg & abs(x) < 0.5)"
SIGNALS = {"x": 0, "x_dot": 1, "theta": 2, "theta_dot": 3}
STL_WINDOW = 1000
"""Env steps per row of each run's ``stl.csv`` (two episodes or more of up to 500 steps)."""
ARMS = arms.ARMS


@dataclass(frozen=True)
class LearnerConfig:
    """Double DQN: Table I of the paper, and the settings it leaves open."""

    gamma: float = 0.95
    """discount factor (Table I)"""
    learning_rate: float = 1e-3
    """Adam learning rate (Table I)"""
    buffer_size: int = 2000
    """uniform replay memory (Table I)"""
    target_update: int = 15
    """target network sync period (Table I), in units of ``target_update_unit``"""
    target_update_unit: Literal["episodes", "steps"] = "episodes"
    """Table I does not say; every 15 episodes kept Q-values in range and learned best at 50k
    steps (docs/results/table1-reading.md)"""
    loss: Literal["mse", "huber"] = "mse"
    """'mse' or 'huber' (SB3's default, under which Table I's settings diverge)"""
    net_arch: tuple[int, ...] = (64, 64)
    """hidden layers of the ReLU MLP"""
    batch_size: int = 64
    learning_starts: int = 100
    train_freq: int = 4
    """env steps between gradient steps (SB3's default; 1 learned worse, table1-reading.md)"""
    exploration_fraction: float = 0.1
    exploration_final_eps: float = 0.05
    implementation: Literal["vectorized", "sb3"] = "vectorized"
    """'vectorized': all seeds of an arm in one process (stlreward.learners); 'sb3': one
    Stable-Baselines3 process per run; the same algorithm (results/vectorized-equivalence.md)"""

    def __post_init__(self) -> None:
        if self.implementation not in ("vectorized", "sb3"):
            raise ConfigError(
                f"learner.implementation must be 'vectorized' or 'sb3', received "
                f"{self.implementation!r}"
            )
        try:  # the learner's own checks (gamma in [0, 1], a positive learning rate, ...)
            self.dqn_settings()
        except LearnerError as error:
            raise ConfigError(f"learner: {error}") from None

    def dqn_settings(self) -> DQNSettings:
        """The vectorised learner's settings (every field but ``implementation``)."""
        names = {f.name for f in fields(DQNSettings)} & {f.name for f in fields(self)}
        return DQNSettings(n_actions=2, **{name: getattr(self, name) for name in names})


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
class CartPoleConfig:
    """The whole experiment: arms × seeds, each a run of ``steps`` env steps."""

    arms: tuple[str, ...] = ARMS
    seeds: int = 10
    first_seed: int = 0
    """seeds are first_seed … first_seed + seeds − 1 (other seeds rerun a study elsewhere)"""
    steps: int = 50_000
    workers: int = 2
    """parallel runs (processes with one torch thread each)"""
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    shaping: Shaping = field(default_factory=paper_shaping)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)

    def __post_init__(self) -> None:
        arms.check_runs(self, DT, SIGNALS)
