"""Case study 1 (paper, Sec. V-A): cart-pole with Double DQN, STL-shaped against vanilla.

See :mod:`stlreward.studies.cartpole.training` for its arms and logs."""

from stlreward.studies.cartpole.training import (
    ARMS,
    CASE_STUDY,
    CartPoleConfig,
    EvaluationConfig,
    LearnerConfig,
    ShapingConfig,
    evaluate,
    evaluate_agents,
    train,
    train_sb3,
    train_vectorized,
)

__all__ = [
    "ARMS",
    "CASE_STUDY",
    "CartPoleConfig",
    "EvaluationConfig",
    "LearnerConfig",
    "ShapingConfig",
    "evaluate",
    "evaluate_agents",
    "train",
    "train_sb3",
    "train_vectorized",
]
