"""Case study 2 (paper, Sec. V-B): quadrotor goal reaching with PPO, STL-shaped against vanilla.

See :mod:`stlreward.studies.quadrotor.training` for its arms and logs."""

from stlreward.studies.quadrotor.training import (
    ARMS,
    CASE_STUDY,
    LEARNING_DESIGN,
    EnvConfig,
    EvaluationConfig,
    LearnerConfig,
    QuadrotorConfig,
    ShapingConfig,
    episode_metrics,
    evaluate,
    learning_design,
    reference_result,
    rollout,
    train,
    write_quadrotor_report,
)

__all__ = [
    "ARMS",
    "CASE_STUDY",
    "EnvConfig",
    "EvaluationConfig",
    "LearnerConfig",
    "QuadrotorConfig",
    "ShapingConfig",
    "LEARNING_DESIGN",
    "evaluate",
    "episode_metrics",
    "learning_design",
    "reference_result",
    "rollout",
    "train",
    "write_quadrotor_report",
]
