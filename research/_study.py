"""The quadrotor case study's names that the analyses use, imported in one place."""

from stlreward.envs.quadrotor_v0 import DT
from stlreward.studies.quadrotor import (
    QuadrotorConfig,
    episode_metrics,
    learning_design,
    rollout,
)
from stlreward.studies.quadrotor.task import GOAL_RADIUS, HOLD_TIME, SIGNALS, SPEC, VELOCITY_COLUMNS

__all__ = [
    "DT",
    "GOAL",
    "OMEGA",
    "POSITION",
    "VELOCITY",
    "YAW",
    "YAW_RATE",
    "GOAL_RADIUS",
    "HOLD_TIME",
    "LAST_SECOND",
    "SPEC",
    "QuadrotorConfig",
    "episode_metrics",
    "learning_design",
    "rollout",
]

LAST_SECOND = round(HOLD_TIME / DT)
"""The steps over which hold is judged (200 at 200 Hz)."""

POSITION, GOAL, OMEGA = SIGNALS["pos"], SIGNALS["goal"], SIGNALS["omega"]
"""Spec (7)'s signals in the observation: the world-frame position, goal and body rates."""
VELOCITY = slice(VELOCITY_COLUMNS[0], VELOCITY_COLUMNS[-1] + 1)
"""The world-frame velocity in the observation (the paper's values 6-8)."""
YAW, YAW_RATE = 5, 11
"""The observation's yaw angle (roll, pitch, yaw at 3, 4, 5) and body rate r."""
